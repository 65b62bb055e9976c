// Butcher tableaux of the explicit Runge-Kutta methods the hold integrator offers
// besides its classical RK4 ([dynamics] integrator, tern/gen/plant_model.hpp): a[i][j]
// (j < i) and the weights b[i]. In double, as published; the integrator rounds them to
// float. tests/test_plant_dynamics.cpp checks the order numerically.
#pragma once

namespace tern::gen::rk {

// Cooper and Verner's 8th-order, 11-stage method (G. J. Cooper, J. H. Verner, "Some
// explicit Runge-Kutta methods of high order", SIAM J. Numer. Anal. 9 (1972) 389-405);
// its weights are those of 5-point Lobatto quadrature.
struct CooperVerner8 {
  static constexpr int kStages = 11, kOrder = 8;
  static constexpr double s = 4.582575694955840006588047193728;  // sqrt(21)
  static constexpr double a[kStages][kStages] = {
      {},
      {1.0 / 2},
      {1.0 / 4, 1.0 / 4},
      {1.0 / 7, -1.0 / 14 + 3 * s / 98, 3.0 / 7 - 5 * s / 49},
      {11.0 / 84 - s / 84, 0, 2.0 / 7 - 4 * s / 63, 1.0 / 12 + s / 252},
      {5.0 / 48 - s / 48, 0, 1.0 / 4 - s / 36, -77.0 / 120 - 7 * s / 180, 63.0 / 80 + 7 * s / 80},
      {5.0 / 21 + s / 42, 0, -48.0 / 35 - 92 * s / 315, 211.0 / 30 + 29 * s / 18, -36.0 / 5 - 23 * s / 14,
       9.0 / 5 + 13 * s / 35},
      {1.0 / 14, 0, 0, 0, 1.0 / 9 + s / 42, 13.0 / 63 + s / 21, 1.0 / 9},
      {1.0 / 32, 0, 0, 0, 91.0 / 576 + 7 * s / 192, 11.0 / 72, -385.0 / 1152 + 25 * s / 384, 63.0 / 128 - 13 * s / 128},
      {1.0 / 14, 0, 0, 0, 1.0 / 9, -733.0 / 2205 + s / 15, 515.0 / 504 - 37 * s / 168, -51.0 / 56 + 11 * s / 56,
       132.0 / 245 - 4 * s / 35},
      {0, 0, 0, 0, -7.0 / 3 - 7 * s / 18, -2.0 / 5 - 28 * s / 45, -91.0 / 24 + 53 * s / 72, 301.0 / 72 - 53 * s / 72,
       28.0 / 45 + 28 * s / 45, 49.0 / 18 + 7 * s / 18},
  };
  static constexpr double b[kStages] = {1.0 / 20, 0, 0, 0, 0, 0, 0, 49.0 / 180, 16.0 / 45, 49.0 / 180, 1.0 / 20};
};

}  // namespace tern::gen::rk
