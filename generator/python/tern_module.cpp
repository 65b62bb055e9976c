// tern._tern: the Python binding (pybind11). A thin layer over the same C++ APIs the
// `tern` verbs call (tern::gen spec/solve/artifact/encode/compile, the runtime's
// lookup, tern::sim), so that Python and the CLI cannot disagree. The pure-Python
// part of the package (generator/python/tern/) documents the API.
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <unistd.h>

#include <atomic>
#include <cstring>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "tern/gen/artifact.hpp"
#include "tern/gen/checkpoint.hpp"
#include "tern/gen/compile.hpp"
#include "tern/gen/encode.hpp"
#include "tern/gen/grid_nodes.hpp"
#include "tern/gen/plant.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"
#include "tern/gen/text.hpp"
#include "tern/policy.hpp"
#include "tern/sim/sim.hpp"
#include "tern/sim/sim_cli.hpp"

namespace py = pybind11;
using namespace tern;

namespace {

// An artifact and where it came from (`tern sim --json` names its source).
struct PyArtifact {
  gen::Artifact a;
  std::string source;
  std::optional<py::dict> solve_stats;  // set by tern.solve: timings, transitions
};
using ArtifactPtr = std::shared_ptr<PyArtifact>;

std::vector<py::ssize_t> shape_of(const gen::ProblemSpec& s) {
  std::vector<py::ssize_t> shape;
  for (const auto& ax : s.axes) shape.push_back(ax.count());
  return shape;
}

// A read-only numpy view of memory owned by `owner` (no copy): writing into an
// artifact's arrays behind its back would break its checksums' promise.
template <class T>
py::array view_of(const T* data, std::vector<py::ssize_t> shape, py::handle owner) {
  py::array a(py::dtype::of<T>(), shape, {}, data, owner);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

LookupMode parse_mode(const std::string& m) {
  if (m == "nearest") return LookupMode::nearest;
  if (m == "vote") return LookupMode::vote;
  throw py::value_error("lookup must be 'nearest' or 'vote' (got '" + m + "')");
}

gen::TableFormat parse_format(const std::string& f) {
  const std::optional<gen::TableFormat> t = gen::parse_table_format(f);
  if (!t) throw py::value_error("format must be packed2, base3, blocks, blocks-flat, runs or auto (got '" + f + "')");
  return *t;
}

// ---- Spec ----

py::dict named_dict(const gen::NamedValues& v) {
  py::dict d;
  for (const auto& [k, x] : v) d[py::str(k)] = x;
  return d;
}

void set_named(gen::NamedValues& v, const py::dict& d, const char* what) {
  for (auto item : d) {
    const std::string key = py::cast<std::string>(item.first);
    auto it = std::find_if(v.begin(), v.end(), [&](const auto& kv) { return kv.first == key; });
    if (it == v.end()) {
      std::string names;
      for (const auto& kv : v) names += (names.empty() ? "" : ", ") + kv.first;
      throw py::key_error(std::string(what) + " '" + key + "' is not one of this plant's: " + names);
    }
    it->second = py::cast<double>(item.second);
  }
}

gen::ProblemSpec spec_from_toml(py::object source, std::optional<std::string> origin) {
  // A path (str or os.PathLike naming an existing file) is read; other text is parsed.
  const py::object os = py::module_::import("os");
  const bool pathlike = py::isinstance(source, os.attr("PathLike"));
  if (pathlike) source = os.attr("fspath")(source);
  const std::string text = py::cast<std::string>(source);
  const bool is_file = pathlike || (text.find('\n') == std::string::npos && access(text.c_str(), R_OK) == 0);
  if (is_file) {
    try {
      return gen::load_spec_file(text);
    } catch (const gen::SpecError&) {
      throw;
    } catch (const std::exception& e) {
      PyErr_SetString(PyExc_OSError, e.what());
      throw py::error_already_set();
    }
  }
  return gen::parse_spec(text, origin.value_or("<string>"));
}

// ---- Artifact ----

ArtifactPtr load(const std::string& path) {
  auto p = std::make_shared<PyArtifact>();
  try {
    p->a = gen::read_artifact(path);
  } catch (const gen::ArtifactError&) {
    throw;
  } catch (const gen::SpecError&) {
    throw;
  } catch (const std::exception& e) {  // cannot open or read: an I/O problem
    PyErr_SetString(PyExc_OSError, e.what());
    throw py::error_already_set();
  }
  p->source = path;
  return p;
}

// Every node's state (n, dims) float32, as the generator places it (gen::node_state).
// half "stored": the grid's nodes; "mirrored": their reflections x -> -x (angles
// wrapped into [0, 2pi) by the runtime's fold on lookup), the other half of a mirror grid.
py::array_t<float> node_states(const gen::ProblemSpec& spec, const std::string& half) {
  if (half != "stored" && half != "mirrored") throw py::value_error("half must be 'stored' or 'mirrored'");
  const GridSpec g = gen::grid_of(spec);
  const uint32_t n = grid_size(g);
  py::array_t<float> out({static_cast<py::ssize_t>(n), static_cast<py::ssize_t>(g.dims)});
  float* x = out.mutable_data();
  for (uint32_t i = 0; i < n; ++i) {
    gen::node_state(g, i, x + static_cast<size_t>(i) * g.dims);
    if (half == "mirrored")
      for (uint32_t d = 0; d < g.dims; ++d) x[static_cast<size_t>(i) * g.dims + d] *= -1.0f;
  }
  return out;
}

// ---- Policy ----

struct PyPolicy {
  GridSpec grid{};
  float torque = 0;
  Encoding encoding = Encoding::packed2;
  std::vector<uint8_t> table;
  LookupMode mode = LookupMode::nearest;
  std::string format, layout;
  bool exact = true;
  PolicyView view() const {
    return PolicyView{&grid, torque, encoding, table.data(), static_cast<uint32_t>(table.size())};
  }
  void check() const {
    if (check_view(view()) != Status::ok)
      throw py::value_error("the runtime cannot use this table for this grid (tern::check_view: bad_table)");
  }
};

PyPolicy policy_from_artifact(const gen::Artifact& a, const std::string& format, const std::string& mode, bool lossless) {
  PyPolicy p;
  p.grid = gen::grid_of(a.spec);
  p.torque = static_cast<float>(a.spec.torque);
  p.mode = parse_mode(mode);
  gen::EncodedTable t;
  {
    py::gil_scoped_release nogil;  // blocks' shape search can take seconds
    t = gen::encode_table(p.grid, a.policy, gen::action_masks(a.policy, a.admissible, lossless), parse_format(format));
  }
  p.encoding = t.encoding;
  p.table = std::move(t.bytes);
  p.format = gen::table_format_name(t.format);
  p.layout = t.layout;
  p.exact = t.exact;
  p.check();
  return p;
}

Encoding parse_encoding(const std::string& e) {
  if (e == "packed2") return Encoding::packed2;
  if (e == "base3") return Encoding::base3;
  if (e == "blocks") return Encoding::blocks;
  if (e == "runs") return Encoding::runs;
  throw py::value_error("encoding must be packed2, base3, blocks or runs (got '" + e + "')");
}

// Runs fn(i, tern::lookup(view, row i, mode)) over the rows of an (..., dims) float32
// array, with the GIL released for big batches. The view was checked once when the
// Policy was made (check_view), so the loop calls the runtime's lookup_usable, which
// is lookup() without its per-call view check, with the mode a constant: the same
// bits (tests/python compares with lookup()), without re-checking per state.
template <LookupMode M, class Fn>
void lookup_rows(const PolicyView& v, const float* x, size_t n, uint32_t dims, Fn& fn) {
  for (size_t i = 0; i < n; ++i) fn(i, detail::lookup_usable(v, x + i * dims, M));
}

template <class Fn>
void for_each_lookup(const PyPolicy& p, const py::array_t<float, py::array::c_style | py::array::forcecast>& s, Fn&& fn) {
  const uint32_t dims = p.grid.dims;
  if (s.ndim() < 1 || s.shape(s.ndim() - 1) != static_cast<py::ssize_t>(dims))
    throw py::value_error("states must have shape (..., " + std::to_string(dims) + ") for this grid");
  const size_t n = static_cast<size_t>(s.size()) / dims;
  const float* x = s.data();
  const PolicyView v = p.view();
  auto run = [&] {
    if (p.mode == LookupMode::vote) lookup_rows<LookupMode::vote>(v, x, n, dims, fn);
    else lookup_rows<LookupMode::nearest>(v, x, n, dims, fn);
  };
  if (n >= 4096) {
    py::gil_scoped_release nogil;
    run();
  } else {
    run();
  }
}

template <class T>
py::array_t<T> empty_like_lead(const py::array_t<float, py::array::c_style | py::array::forcecast>& s) {
  std::vector<py::ssize_t> lead(s.shape(), s.shape() + (s.ndim() > 0 ? s.ndim() - 1 : 0));
  return py::array_t<T>(lead);
}

// ---- solve ----

// What the solver's callbacks share with Python. Callbacks run on the calling thread
// (on_phase on OpenMP's thread 0, which is it) and take the GIL only for their moment.
struct SolveBridge {
  py::object progress;
  bool main_thread = false;
  std::atomic<bool> stop{false};
  bool interrupted_by_signal = false;
  std::optional<py::error_already_set> error;  // raised by the progress callback

  // Polls Python's signal handlers (Ctrl-C -> KeyboardInterrupt) and keeps the
  // interrupt to raise once the solver has stopped cleanly, checkpoint written.
  void poll_signals() {
    if (!main_thread || stop.load()) return;
    if (PyErr_CheckSignals() != 0) {
      if (PyErr_ExceptionMatches(PyExc_KeyboardInterrupt)) {
        PyErr_Clear();
        interrupted_by_signal = true;
      } else {
        error.emplace();  // fetches the pending exception
      }
      stop = true;
    }
  }
  void call(const py::dict& d) {
    if (progress.is_none() || stop.load()) return;
    try {
      progress(d);
    } catch (py::error_already_set& e) {
      // Ctrl-C while Python code runs lands here: an interrupt, not the callback's error.
      if (e.matches(PyExc_KeyboardInterrupt)) interrupted_by_signal = true;
      else error.emplace(std::move(e));
      stop = true;
    }
  }
};

ArtifactPtr solve(const gen::ProblemSpec& spec, int threads, py::object progress, std::optional<std::string> checkpoint,
                  double checkpoint_seconds, bool resume) {
  gen::validate(spec);
  SolveBridge bridge;
  bridge.progress = progress;
  bridge.main_thread = py::module_::import("threading").attr("current_thread")().is(
      py::module_::import("threading").attr("main_thread")());
  gen::SolveOptions opt;
  opt.threads = threads;
  opt.on_phase = [&](const char* phase, double f) {
    py::gil_scoped_acquire gil;
    bridge.poll_signals();
    py::dict d;
    d["phase"] = phase;
    d["fraction"] = f;
    bridge.call(d);
  };
  opt.on_sweep = [&](const gen::SweepProgress& p) {
    py::gil_scoped_acquire gil;
    bridge.poll_signals();
    py::dict d;
    d["phase"] = "sweep";
    d["sweep"] = p.record.sweep;
    d["max_delta"] = p.record.max_delta;
    d["changed"] = p.record.changed;
    d["seconds"] = p.seconds;
    d["elapsed"] = p.elapsed;
    d["max_sweeps"] = p.max_sweeps;
    bridge.call(d);
  };
  opt.stop_requested = [&] {
    py::gil_scoped_acquire gil;
    bridge.poll_signals();
    return bridge.stop.load();
  };
  gen::SolveState resumed;
  if (checkpoint) {
    // As `tern solve`: checkpoints every checkpoint_seconds of sweeping and on a stop.
    opt.checkpoint_seconds = checkpoint_seconds;
    opt.on_checkpoint = [path = *checkpoint](const gen::SolveState& st) { gen::write_checkpoint(st, path); };
    if (resume && access(checkpoint->c_str(), F_OK) == 0) {
      resumed = gen::read_checkpoint(*checkpoint);
      if (resumed.spec_hash != gen::spec_hash(spec))
        throw py::value_error(*checkpoint + " was written for another spec (hash differs); delete it or solve that spec");
      opt.resume = &resumed;
    }
  } else if (resume) {
    throw py::value_error("resume=True needs checkpoint=PATH");
  }
  gen::SolveResult r;
  {
    py::gil_scoped_release nogil;
    r = gen::solve(spec, opt);
  }
  if (bridge.error) throw *bridge.error;
  if (r.interrupted) {
    std::string msg = "interrupted after sweep " + std::to_string(r.sweeps);
    msg += checkpoint ? "; checkpoint in " + *checkpoint + "; call solve again with resume=True to continue"
                      : " (no checkpoint: pass checkpoint=PATH to keep the work)";
    PyErr_SetString(PyExc_KeyboardInterrupt, msg.c_str());
    throw py::error_already_set();
  }
  py::dict stats;
  stats["sweep_seconds"] = r.sweep_seconds;
  stats["total_seconds"] = r.total_seconds;
  stats["transitions_seconds"] = r.transition_stats.seconds;
  stats["transitions"] = r.transition_stats.transitions;
  stats["dynamic_nodes"] = r.dynamic_nodes;
  auto p = std::make_shared<PyArtifact>();
  p->a = gen::make_artifact(spec, std::move(r));
  p->solve_stats = stats;
  if (checkpoint) std::remove(checkpoint->c_str());  // the artifact supersedes it, as in `tern solve`
  if (!p->a.converged)
    PyErr_WarnEx(PyExc_RuntimeWarning, "value iteration did not converge within max_sweeps", 1);
  return p;
}

// ---- sim ----

// The keyword options of tern.sim, named as `tern sim`'s flags (dashes -> underscores),
// into the CLI's own option struct: the same defaults and the same resolution.
struct SimRequest {
  sim::SimCliOptions cli;
  std::string format;
  bool lossless = false;
  std::vector<ArtifactPtr> bank;  // `tern sim --bank`: policies solved for other models of the plant
};

SimRequest sim_request(const py::kwargs& kw) {
  SimRequest q;
  sim::SimCliOptions& o = q.cli;
  for (auto item : kw) {
    const std::string k = py::cast<std::string>(item.first);
    const py::handle v = item.second;
    if (v.is_none()) continue;
    if (k == "trials") o.trials = py::cast<uint32_t>(v);
    else if (k == "seed") o.seed = py::cast<uint64_t>(v);
    else if (k == "duration") o.duration = py::cast<double>(v);
    else if (k == "rate") o.rate = py::cast<double>(v);
    else if (k == "lookup") o.lookup = py::cast<std::string>(v), parse_mode(o.lookup);
    else if (k == "noise_angle") o.noise_angle_deg = py::cast<double>(v);
    else if (k == "noise_velocity") o.noise_velocity_degps = py::cast<double>(v);
    else if (k == "encoder_counts") o.encoder_counts = py::cast<uint32_t>(v);
    else if (k == "delay_ticks") o.delay_ticks = py::cast<uint32_t>(v);
    else if (k == "threads") o.threads = py::cast<int>(v);
    else if (k == "plant_step_ms") o.plant_step_ms = py::cast<double>(v);
    else if (k == "budget_us") o.budget_us = py::cast<double>(v);
    else if (k == "disturbance_rate") o.disturbance_rate = py::cast<double>(v);
    else if (k == "disturbance_torque") o.disturbance_torque = py::cast<double>(v);
    else if (k == "disturbance_ms") o.disturbance_ms = py::cast<double>(v);
    else if (k == "param_error") o.param_error_pct = py::cast<double>(v);
    else if (k == "param_scale") {
      if (py::isinstance<py::dict>(v)) {
        for (auto kv : py::reinterpret_borrow<py::dict>(v))
          o.param_scale.push_back(py::cast<std::string>(kv.first) + "=" +
                                  py::cast<std::string>(py::repr(py::float_(py::reinterpret_borrow<py::object>(kv.second)))));
      } else {
        o.param_scale = py::cast<std::vector<std::string>>(v);
      }
    } else if (k == "bank") {
      for (auto b : py::reinterpret_borrow<py::iterable>(v)) {
        if (!py::isinstance<PyArtifact>(b))
          throw py::type_error("tern.sim: bank takes a list of artifacts (tern.load or tern.solve)");
        q.bank.push_back(py::cast<ArtifactPtr>(b));
      }
    } else if (k == "bank_memory") o.bank_memory_s = py::cast<double>(v);
    else if (k == "bank_hysteresis") o.bank_hysteresis = py::cast<double>(v);
    else if (k == "format") q.format = py::cast<std::string>(v);
    else if (k == "lossless") q.lossless = py::cast<bool>(v);
    else
      throw py::type_error("tern.sim: unknown option '" + k + "' (the options of `tern sim`, dashes as underscores)");
  }
  return q;
}

// The view `tern sim` runs over: the artifact's packed2 image, or with format the
// table `tern compile --format` would write.
struct SimPolicy {
  sim::PolicyImage image;
  gen::EncodedTable encoded;
  PolicyView view{};
};

std::unique_ptr<SimPolicy> sim_policy(const gen::Artifact& a, const SimRequest& q) {
  auto p = std::make_unique<SimPolicy>();
  p->image = sim::make_policy_image(a.spec, a.policy);
  p->view = p->image.view();
  if (!q.format.empty()) {
    p->encoded = gen::encode_table(p->image.grid, a.policy, gen::action_masks(a.policy, a.admissible, q.lossless),
                                   parse_format(q.format));
    p->view = PolicyView{&p->image.grid, p->image.torque, p->encoded.encoding, p->encoded.bytes.data(),
                         static_cast<uint32_t>(p->encoded.bytes.size())};
  }
  if (check_view(p->view) != Status::ok)
    throw py::value_error("the runtime cannot use this policy's grid (check_view)");
  return p;
}

sim::SimSettings sim_settings(const gen::Artifact& a, const SimRequest& q) {
  try {
    sim::SimSettings s = sim::resolve_sim_options(q.cli, a.spec);
    sim::check_settings(s, a.spec);
    return s;
  } catch (const std::invalid_argument& e) {
    throw py::value_error(e.what());
  }
}

// bank=[...]: each artifact's policy in the request's format, added to the simulator
// with its spec's model (std::invalid_argument for a policy that cannot join).
std::vector<std::unique_ptr<SimPolicy>> bank_policies(const SimRequest& q) {
  std::vector<std::unique_ptr<SimPolicy>> bank;
  for (const ArtifactPtr& b : q.bank) bank.push_back(sim_policy(b->a, q));
  return bank;
}
void add_bank(sim::Simulator& simulator, const SimRequest& q, const std::vector<std::unique_ptr<SimPolicy>>& bank) {
  for (size_t i = 0; i < bank.size(); ++i) simulator.add_bank_policy(bank[i]->view, q.bank[i]->a.spec);
}

py::dict sim_run(const ArtifactPtr& art, const py::kwargs& kw) {
  const gen::Artifact& a = art->a;
  const SimRequest q = sim_request(kw);
  const auto pol = sim_policy(a, q);
  const sim::SimSettings s = sim_settings(a, q);
  const auto bank = bank_policies(q);
  sim::RunResult r;
  std::string json, refused;
  {
    py::gil_scoped_release nogil;
    sim::Simulator simulator(a.spec);
    try {
      add_bank(simulator, q, bank);
      r = simulator.run(pol->view, s);
    } catch (const std::invalid_argument& e) {
      refused = e.what();
    }
    if (refused.empty()) json = sim::summary_json(a.spec, art->source, {&r});
  }
  if (!refused.empty()) throw py::value_error(refused);
  // The metrics exactly as `tern sim --json` writes them, parsed.
  py::dict out = py::module_::import("json").attr("loads")(json);
  const size_t n = r.trials.size(), dims = a.spec.axes.size();
  py::array_t<uint32_t> trial(n), ticks(n), clamped(n);
  py::array_t<double> x0({n, dims}), x_end({n, dims}), t_goal(n), t_height(n);
  py::array_t<bool> success(n), height_only(n), hold(n), start_in_goal(n), left_limits(n);
  for (size_t i = 0; i < n; ++i) {
    const sim::TrialResult& t = r.trials[i];
    trial.mutable_at(i) = t.trial;
    ticks.mutable_at(i) = t.ticks;
    clamped.mutable_at(i) = t.clamped;
    for (size_t d = 0; d < dims; ++d) x0.mutable_at(i, d) = t.x0[d], x_end.mutable_at(i, d) = t.x_end[d];
    t_goal.mutable_at(i) = t.t_goal;  // -1: never (empty in `tern sim --csv`)
    t_height.mutable_at(i) = t.t_height;
    success.mutable_at(i) = t.success;
    height_only.mutable_at(i) = t.height_only;
    hold.mutable_at(i) = t.hold;
    start_in_goal.mutable_at(i) = t.start_in_goal;
    left_limits.mutable_at(i) = t.left_limits;
  }
  py::dict per;
  per["trial"] = trial;
  per["x0"] = x0;
  per["success"] = success;
  per["t_goal"] = t_goal;
  per["height_only"] = height_only;
  per["t_height"] = t_height;
  per["hold"] = hold;
  per["start_in_goal"] = start_in_goal;
  per["control_steps"] = ticks;
  per["clamped_lookups"] = clamped;
  per["left_limits"] = left_limits;
  per["x_end"] = x_end;
  if (!bank.empty()) {  // which policy of the bank each trial ended on (0: the artifact's), and its switches
    py::array_t<uint32_t> final_policy(n), switches(n);
    for (size_t i = 0; i < n; ++i)
      final_policy.mutable_at(i) = r.trials[i].bank_final, switches.mutable_at(i) = r.trials[i].bank_switches;
    per["bank_final"] = final_policy;
    per["bank_switches"] = switches;
  }
  out["per_trial"] = per;
  if (!q.format.empty()) out["table"] = py::make_tuple(pol->encoded.layout, pol->encoded.bytes.size());
  return out;
}

py::dict sim_trajectory(const ArtifactPtr& art, uint32_t index, const py::kwargs& kw) {
  const gen::Artifact& a = art->a;
  const SimRequest q = sim_request(kw);
  const auto pol = sim_policy(a, q);
  const sim::SimSettings s = sim_settings(a, q);
  const auto bank = bank_policies(q);
  std::vector<sim::TrajectorySample> samples;
  sim::TrialResult t;
  std::string refused;
  {
    py::gil_scoped_release nogil;
    sim::Simulator simulator(a.spec);
    try {
      add_bank(simulator, q, bank);
      t = simulator.trial(pol->view, s, index, &samples);
    } catch (const std::invalid_argument& e) {
      refused = e.what();
    }
  }
  if (!refused.empty()) throw py::value_error(refused);
  const size_t n = samples.size(), dims = a.spec.axes.size();
  py::array_t<double> tt(n), x({n, dims}), tip(n);
  py::array_t<float> measured({n, dims}), torque(n);
  py::array_t<bool> in_goal(n);
  for (size_t i = 0; i < n; ++i) {
    tt.mutable_at(i) = samples[i].t;
    for (size_t d = 0; d < dims; ++d) x.mutable_at(i, d) = samples[i].x[d], measured.mutable_at(i, d) = samples[i].measured[d];
    torque.mutable_at(i) = samples[i].torque;
    in_goal.mutable_at(i) = samples[i].in_goal;
    tip.mutable_at(i) = samples[i].tip_height;
  }
  py::dict out;
  out["t"] = tt;
  out["x"] = x;
  out["measured"] = measured;
  out["torque"] = torque;
  out["in_goal"] = in_goal;
  out["tip_height"] = tip;
  out["success"] = t.success;
  out["t_goal"] = t.t_goal;
  out["trial"] = t.trial;
  return out;
}

}  // namespace

PYBIND11_MODULE(_tern, m) {
  m.doc() = "tern's C++ core (see the tern package for the documented API)";
  m.attr("__version__") = TERN_VERSION;
  m.attr("format_version") = kFormatVersion;
  PYBIND11_NUMPY_DTYPE(gen::SweepRecord, sweep, max_delta, changed);  // the convergence log, without a copy
  static py::exception<gen::SpecError> spec_error(m, "SpecError", PyExc_ValueError);
  static py::exception<gen::ArtifactError> artifact_error(m, "ArtifactError", PyExc_ValueError);
  static py::exception<gen::CompileError> compile_error(m, "CompileError", PyExc_ValueError);
  static py::exception<gen::PlantError> plant_error(m, "PlantError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const gen::SpecError& e) {
      spec_error(e.what());
    } catch (const gen::ArtifactError& e) {
      artifact_error(e.what());
    } catch (const gen::CompileError& e) {
      compile_error(e.what());
    } catch (const gen::PlantError& e) {
      plant_error(e.what());
    }
  });

  py::class_<gen::AxisSpec>(m, "Axis")
      .def(py::init<>())
      .def_readwrite("name", &gen::AxisSpec::name)
      .def_property(
          "kind", [](const gen::AxisSpec& a) { return std::string(axis_kind_name(a.kind)); },
          [](gen::AxisSpec& a, const std::string& k) {
            if (k == "bounded") a.kind = AxisKind::bounded;
            else if (k == "periodic") a.kind = AxisKind::periodic;
            else if (k == "mirror") a.kind = AxisKind::mirror;
            else throw py::value_error("kind must be bounded, periodic or mirror");
          })
      .def_readwrite("degrees", &gen::AxisSpec::degrees)
      .def_readwrite("min", &gen::AxisSpec::min)
      .def_readwrite("max", &gen::AxisSpec::max)
      .def_readwrite("step", &gen::AxisSpec::step)
      .def_readwrite("saturate", &gen::AxisSpec::saturate)
      .def_property_readonly("count", &gen::AxisSpec::count)
      .def("__repr__", [](const gen::AxisSpec& a) {
        return "Axis(" + a.name + ", " + axis_kind_name(a.kind) + ", " + std::to_string(a.min) + ".." +
               std::to_string(a.max) + " step " + std::to_string(a.step) + (a.degrees ? " deg" : "") + ", " +
               std::to_string(a.count()) + " nodes)";
      });

  py::class_<gen::ProblemSpec>(m, "Spec")
      .def(py::init<>())
      .def_static("preset", [](const std::string& n) { return gen::preset(n); }, py::arg("name"))
      .def_static("presets", &gen::preset_names)
      .def_static("default", &gen::default_spec, py::arg("plant"), py::arg("dims"))
      .def_static("from_toml", &spec_from_toml, py::arg("text_or_path"), py::arg("origin") = py::none())
      .def("to_toml", [](const gen::ProblemSpec& s) { return gen::to_toml(s); })
      .def("validate", [](const gen::ProblemSpec& s) { gen::validate(s); })
      .def_property_readonly("hash", [](const gen::ProblemSpec& s) { return gen::hex64(gen::spec_hash(s)); })
      .def_property_readonly("node_count", [](const gen::ProblemSpec& s) { return gen::node_count(s); })
      .def_property_readonly("shape", [](const gen::ProblemSpec& s) { return py::tuple(py::cast(shape_of(s))); })
      .def_property_readonly("dims", [](const gen::ProblemSpec& s) { return s.axes.size(); })
      .def("solve_memory_bytes", [](const gen::ProblemSpec& s) { return gen::solve_memory_bytes(s); })
      .def("coarsen", &gen::coarsen, py::arg("factor"))
      .def_readwrite("name", &gen::ProblemSpec::name)
      .def_readwrite("plant", &gen::ProblemSpec::plant)
      .def_property(
          "plant_params", [](const gen::ProblemSpec& s) { return named_dict(s.plant_params); },
          [](gen::ProblemSpec& s, const py::dict& d) { set_named(s.plant_params, d, "plant parameter"); })
      .def_property(
          "goal_params", [](const gen::ProblemSpec& s) { return named_dict(s.goal_params); },
          [](gen::ProblemSpec& s, const py::dict& d) { set_named(s.goal_params, d, "goal parameter"); })
      .def_readwrite("axes", &gen::ProblemSpec::axes)
      .def_readwrite("torque", &gen::ProblemSpec::torque)
      .def_readwrite("dt", &gen::ProblemSpec::dt)
      .def_readwrite("substeps_min", &gen::ProblemSpec::substeps_min)
      .def_readwrite("substeps_max", &gen::ProblemSpec::substeps_max)
      .def_readwrite("max_substep_angle", &gen::ProblemSpec::max_substep_angle)
      .def_property(
          "integrator", [](const gen::ProblemSpec& s) { return std::string(gen::integrator_name(s.integrator)); },
          [](gen::ProblemSpec& s, const std::string& v) {
            if (v == "rk4") s.integrator = gen::Integrator::rk4;
            else if (v == "rk8") s.integrator = gen::Integrator::rk8;
            else throw py::value_error("integrator must be 'rk4' or 'rk8'");
          })
      .def_property(
          "sweep_order", [](const gen::ProblemSpec& s) { return std::string(gen::sweep_order_name(s.sweep_order)); },
          [](gen::ProblemSpec& s, const std::string& v) {
            if (v == "jacobi") s.sweep_order = gen::SweepOrder::jacobi;
            else if (v == "slabs") s.sweep_order = gen::SweepOrder::slabs;
            else throw py::value_error("sweep_order must be 'jacobi' or 'slabs'");
          })
      .def_property(
          "value", [](const gen::ProblemSpec& s) { return std::string(gen::value_kind_name(s.value)); },
          [](gen::ProblemSpec& s, const std::string& v) {
            if (v == "discounted") s.value = gen::ValueKind::discounted;
            else if (v == "steps") s.value = gen::ValueKind::steps;
            else throw py::value_error("value must be 'discounted' or 'steps'");
          })
      .def_readwrite("horizon", &gen::ProblemSpec::horizon)
      .def_readwrite("gamma", &gen::ProblemSpec::gamma)
      .def_readwrite("epsilon", &gen::ProblemSpec::epsilon)
      .def_readwrite("max_sweeps", &gen::ProblemSpec::max_sweeps)
      .def_readwrite("reward_goal", &gen::ProblemSpec::reward_goal)
      .def_readwrite("reward_out", &gen::ProblemSpec::reward_out)
      .def_readwrite("samples_per_cell", &gen::ProblemSpec::samples_per_cell)
      .def_property(
          "stochastic_rows",
          [](const gen::ProblemSpec& s) { return std::string(gen::stochastic_rows_name(s.stochastic_rows)); },
          [](gen::ProblemSpec& s, const std::string& v) {
            if (v == "automatic") s.stochastic_rows = gen::StochasticRows::automatic;
            else if (v == "merged") s.stochastic_rows = gen::StochasticRows::merged;
            else if (v == "samples") s.stochastic_rows = gen::StochasticRows::samples;
            else throw py::value_error("stochastic_rows must be 'automatic', 'merged' or 'samples'");
          })
      .def_readwrite("admissible_delta", &gen::ProblemSpec::admissible_delta)
      .def_property(
          "admissible_holds", [](const gen::ProblemSpec& s) { return s.admissible_holds; },
          [](gen::ProblemSpec& s, std::optional<double> m) { s.admissible_holds = m; })
      // [care]: compressed tables hold the policy only where the closed loop goes (0 trials: everywhere)
      .def_property(
          "care_trials", [](const gen::ProblemSpec& s) { return s.care.trials; },
          [](gen::ProblemSpec& s, uint32_t n) { s.care.trials = n; })
      .def_property(
          "care_rates", [](const gen::ProblemSpec& s) { return s.care.rates; },
          [](gen::ProblemSpec& s, const std::vector<double>& r) { s.care.rates = r; })
      .def_property(
          "care_dilation", [](const gen::ProblemSpec& s) { return s.care.dilation; },
          [](gen::ProblemSpec& s, uint32_t d) { s.care.dilation = d; })
      .def_property(
          "care_shell_holds", [](const gen::ProblemSpec& s) { return s.care.shell_holds; },
          [](gen::ProblemSpec& s, std::optional<double> m) { s.care.shell_holds = m; })
      .def("nodes", [](const gen::ProblemSpec& s, const std::string& half) { return node_states(s, half); },
           py::arg("half") = "stored")
      .def("__eq__", [](const gen::ProblemSpec& a, const gen::ProblemSpec& b) { return gen::to_toml(a) == gen::to_toml(b); })
      .def("__copy__", [](const gen::ProblemSpec& s) { return s; })
      .def("__deepcopy__", [](const gen::ProblemSpec& s, py::dict) { return s; })
      .def("__repr__", [](const gen::ProblemSpec& s) {
        std::string shape;
        for (const auto& ax : s.axes) shape += (shape.empty() ? "" : "x") + std::to_string(ax.count());
        return "Spec(" + s.name + ", plant " + s.plant + ", " + shape + " nodes)";
      });

  py::class_<PyArtifact, ArtifactPtr>(m, "Artifact")
      .def("save",
           [](PyArtifact& p, const std::string& path) {
             gen::write_artifact(p.a, path);
             p.source = path;
           },
           py::arg("path"))
      .def_property_readonly("spec", [](const PyArtifact& p) { return p.a.spec; })
      .def_property_readonly("spec_toml", [](const PyArtifact& p) { return p.a.spec_toml; })
      .def_property_readonly("hash", [](const PyArtifact& p) { return gen::hex64(p.a.spec_hash); })
      .def_property_readonly("generator_version", [](const PyArtifact& p) { return p.a.generator_version; })
      .def_property_readonly("sweeps", [](const PyArtifact& p) { return p.a.sweeps; })
      .def_property_readonly("converged", [](const PyArtifact& p) { return p.a.converged; })
      .def_property_readonly("source", [](const PyArtifact& p) { return p.source; })
      .def_property_readonly("solve_stats", [](const PyArtifact& p) -> py::object {
        return p.solve_stats ? py::object(*p.solve_stats) : py::none();
      })
      .def_property_readonly("values",
                             [](py::object self) {
                               const PyArtifact& p = self.cast<const PyArtifact&>();
                               return view_of(p.a.values.data(), shape_of(p.a.spec), self);
                             })
      .def_property_readonly("policy",
                             [](py::object self) {
                               const PyArtifact& p = self.cast<const PyArtifact&>();
                               return view_of(p.a.policy.data(), shape_of(p.a.spec), self);
                             })
      .def_property_readonly("admissible",
                             [](py::object self) -> py::object {
                               const PyArtifact& p = self.cast<const PyArtifact&>();
                               if (p.a.admissible.empty()) return py::none();
                               return view_of(p.a.admissible.data(), shape_of(p.a.spec), self);
                             })
      .def_property_readonly("log",
                             [](py::object self) {
                               const PyArtifact& p = self.cast<const PyArtifact&>();
                               return view_of(p.a.log.data(), {static_cast<py::ssize_t>(p.a.log.size())}, self);
                             })
      .def_property_readonly("grid",
                             [](const PyArtifact& p) {
                               // Node coordinates per axis [rad, rad/s], float32 as the runtime's grid holds them.
                               const GridSpec g = gen::grid_of(p.a.spec);
                               py::list axes;
                               for (uint32_t d = 0; d < g.dims; ++d) {
                                 py::array_t<float> c(g.axis[d].count);
                                 for (uint32_t i = 0; i < g.axis[d].count; ++i)
                                   c.mutable_at(i) = g.axis[d].min + g.axis[d].step * static_cast<float>(i);
                                 axes.append(c);
                               }
                               return py::tuple(axes);
                             })
      .def("nodes", [](const PyArtifact& p, const std::string& half) { return node_states(p.a.spec, half); },
           py::arg("half") = "stored")
      .def("__repr__", [](const PyArtifact& p) {
        return "Artifact(" + p.a.spec.name + ", " + std::to_string(p.a.policy.size()) + " nodes, " +
               std::to_string(p.a.sweeps) + " sweeps" + (p.a.converged ? ", converged" : ", NOT converged") +
               (p.source.empty() ? "" : ", " + p.source) + ")";
      });

  py::class_<PyPolicy>(m, "Policy")
      .def(py::init([](const ArtifactPtr& a, const std::string& format, const std::string& lookup, bool lossless) {
             return policy_from_artifact(a->a, format, lookup, lossless);
           }),
           py::arg("artifact"), py::arg("format") = "packed2", py::arg("lookup") = "nearest", py::arg("lossless") = false)
      .def_static("from_table",
                  [](const gen::ProblemSpec& spec, py::bytes table, const std::string& encoding, const std::string& lookup) {
                    PyPolicy p;
                    p.grid = gen::grid_of(spec);
                    p.torque = static_cast<float>(spec.torque);
                    p.encoding = parse_encoding(encoding);
                    p.mode = parse_mode(lookup);
                    const std::string t = table;
                    p.table.assign(t.begin(), t.end());
                    p.format = encoding;
                    p.check();
                    return p;
                  },
                  py::arg("spec"), py::arg("table"), py::arg("encoding") = "packed2", py::arg("lookup") = "nearest")
      .def_property_readonly("table", [](const PyPolicy& p) {
        return py::bytes(reinterpret_cast<const char*>(p.table.data()), p.table.size());
      })
      .def_property_readonly("encoding", [](const PyPolicy& p) { return std::string(encoding_name(p.encoding)); })
      .def_property_readonly("format", [](const PyPolicy& p) { return p.format; })
      .def_property_readonly("layout", [](const PyPolicy& p) { return p.layout; })
      .def_property_readonly("exact", [](const PyPolicy& p) { return p.exact; })
      .def_property_readonly("torque", [](const PyPolicy& p) { return p.torque; })
      .def_property_readonly("dims", [](const PyPolicy& p) { return p.grid.dims; })
      .def_property(
          "lookup_mode", [](const PyPolicy& p) { return std::string(p.mode == LookupMode::vote ? "vote" : "nearest"); },
          [](PyPolicy& p, const std::string& m) { p.mode = parse_mode(m); })
      // The torques of an (..., dims) array of states: tern::lookup on each row.
      .def("__call__",
           [](const PyPolicy& p, const py::array_t<float, py::array::c_style | py::array::forcecast>& s) {
             py::array_t<float> out = empty_like_lead<float>(s);
             float* o = out.mutable_data();
             for_each_lookup(p, s, [o](size_t i, const Action& a) { o[i] = a.torque; });
             return out;
           },
           py::arg("states"))
      // (sign int8, torque float32, status uint8: tern::Status) per state.
      .def("lookup",
           [](const PyPolicy& p, const py::array_t<float, py::array::c_style | py::array::forcecast>& s) {
             py::array_t<int8_t> sign = empty_like_lead<int8_t>(s);
             py::array_t<float> torque = empty_like_lead<float>(s);
             py::array_t<uint8_t> status = empty_like_lead<uint8_t>(s);
             int8_t* sg = sign.mutable_data();
             float* tq = torque.mutable_data();
             uint8_t* st = status.mutable_data();
             for_each_lookup(p, s, [&](size_t i, const Action& a) {
               sg[i] = a.sign, tq[i] = a.torque, st[i] = static_cast<uint8_t>(a.status);
             });
             return py::make_tuple(sign, torque, status);
           },
           py::arg("states"))
      .def("signs",
           [](const PyPolicy& p, const py::array_t<float, py::array::c_style | py::array::forcecast>& s) {
             py::array_t<int8_t> out = empty_like_lead<int8_t>(s);
             int8_t* o = out.mutable_data();
             for_each_lookup(p, s, [o](size_t i, const Action& a) { o[i] = a.sign; });
             return out;
           },
           py::arg("states"))
      // One state (a sequence of dims floats): (sign, torque, status), for a Python loop.
      .def("action",
           [](const PyPolicy& p, py::handle state) {
             float x[kMaxAxes] = {0, 0, 0, 0};
             const uint32_t dims = p.grid.dims;
             PyObject* seq = PySequence_Fast(state.ptr(), "state must be a sequence of floats");
             if (seq == nullptr) throw py::error_already_set();
             const py::object hold = py::reinterpret_steal<py::object>(seq);
             if (PySequence_Fast_GET_SIZE(seq) != static_cast<py::ssize_t>(dims))
               throw py::value_error("state must have " + std::to_string(dims) + " values for this grid");
             PyObject** items = PySequence_Fast_ITEMS(seq);
             for (uint32_t d = 0; d < dims; ++d) {
               const double v = PyFloat_AsDouble(items[d]);
               if (v == -1.0 && PyErr_Occurred()) throw py::error_already_set();
               x[d] = static_cast<float>(v);
             }
             const Action a = lookup(p.view(), x, p.mode);
             return py::make_tuple(a.sign, a.torque, static_cast<int>(a.status));
           },
           py::arg("state"));

  m.def("load", &load, py::arg("path"));
  m.def("solve", &solve, py::arg("spec"), py::arg("threads") = 0, py::arg("progress") = py::none(),
        py::arg("checkpoint") = py::none(), py::arg("checkpoint_seconds") = 60.0, py::arg("resume") = false);
  m.def(
      "compile",
      [](const ArtifactPtr& a, const std::string& format, const std::string& name, const std::string& table_form,
         bool lossless) {
        const std::optional<gen::TableStorage> storage = gen::parse_table_storage(table_form);
        if (!storage || *storage == gen::TableStorage::incbin)
          throw py::value_error("table_form must be auto, array or string (incbin writes files: use `tern compile`)");
        gen::CompileOptions opt;
        opt.name = name;
        opt.table_storage = *storage;
        opt.format = parse_format(format);
        opt.lossless = lossless;
        py::gil_scoped_release nogil;
        return gen::compile_policy(a->a, opt).header;
      },
      py::arg("artifact"), py::arg("format") = "packed2", py::arg("name") = "", py::arg("table_form") = "auto",
      py::arg("lossless") = false);
  m.def("sim", &sim_run, py::arg("artifact"));
  m.def("trajectory", &sim_trajectory, py::arg("artifact"), py::arg("trial") = 0);
  m.def("plants", [] {
    py::list out;
    for (const gen::PlantInfo& p : gen::plant_registry()) out.append(p.name);
    return out;
  });
  m.def("load_plants", &gen::load_plant_library, py::arg("path"));
}
