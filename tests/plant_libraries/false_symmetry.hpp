// A plant that declares the symmetry x -> -x, u -> -u but has a constant bias: the
// library must be refused when it is loaded.
#pragma once
#include "tern/plants/declare.hpp"

template <class Math>
struct FalseSymmetry {
  static constexpr int kDims = 2;
  double tol;
  template <class D>
  static void declare(D& d) {
    d.plant("false-symmetry", "test: a symmetry it does not have");
    d.goal("tolerance", &FalseSymmetry::tol, 0.1, "", tern::plants::positive(), "goal: |x|, |v| <= this");
    d.axis("x", "m", tern::plants::AxisType::bounded, -1, 1, 0.1);
    d.axis("v", "m/s", tern::plants::AxisType::bounded, -1, 1, 0.1);
    d.action("force", "N", 1.0);
    d.symmetric();
  }
  template <class T> void deriv(const T* x, T u, T* dx) const { dx[0] = x[1], dx[1] = u + T(0.3); }
  template <class T> bool in_goal(const T* x) const {
    return (Math::fabs(x[0]) <= static_cast<T>(tol)) & (Math::fabs(x[1]) <= static_cast<T>(tol));
  }
};
