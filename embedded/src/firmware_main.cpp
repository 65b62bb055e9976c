// tern embedded: the firmware image. The fixed-rate controller of firmware_sim
// (tern::fw::Controller + FixedRateScheduler, compiled against a generated policy
// header), driven by SysTick at the control rate, closing the loop around a plant
// model integrated on the target, over a set of seeded trials. Results go to the
// host through semihosting; the exit status says whether the run kept real time.
//
//   firmware side   SysTick_Handler: read the sensors, scheduler.poll(), write the
//                   torque. The time base is the tick count: release k at k * period.
//   plant side      main(): for each trial draws the start state exactly as the host
//                   simulator does (seed, trial), integrates the plant by RK4 in double
//                   between ticks, evaluates the metrics on the true state.
//
// Built by embedded/CMakeLists.txt with
//   TERN_POLICY_HEADER / TERN_POLICY_NS   the generated policy (tern compile)
//   TERN_IMAGE_CONFIG                     the plant and protocol (tern embedded config),
//                                         the same settings as `tern sim ARTIFACT <options>`
// Output, one line per trial (doubles as their 64-bit patterns, exact):
//   @trial i=.. x0=.. success=.. t_goal=.. height=.. t_height=.. hold=.. start=.. steps=..
//          clamped=.. invalid=.. reserved=.. missed=.. overruns=.. max_step=.. end=..
// then @summary and @done; `tern embedded check ARTIFACT LOG` compares the
// trials with the host's.
//
// Exit status: 0 the run completed and kept real time (every release served with
// the plant ready: no late plant step, no missed release); 1 otherwise; 2 the policy
// fails tern::check_view; 3 a fault.
// Run under QEMU with -icount shift=0,sleep=off: virtual time then advances by one
// nanosecond per instruction and jumps over WFI, so ticks cost nothing while waiting.
#include <math.h>
#include <stdint.h>

#include TERN_POLICY_HEADER
#include TERN_IMAGE_CONFIG
#include "tern/emb/board.hpp"
#include "tern/emb/plants.hpp"
#include "tern/fw/rng.hpp"
#include "tern/emb/semihost.h"
#include "tern/fw/controller.hpp"
#include "tern/checksum.hpp"

extern "C" uint32_t tern_stack_peak(void);
extern "C" uint32_t tern_stack_size(void);
extern "C" void SysTick_Handler(void);

namespace {

namespace policy = TERN_POLICY_NS;
namespace cfg = tern_image;
using tern::emb::systick;

static_assert(policy::kFormatVersion == tern::kFormatVersion, "policy header and runtime disagree on the format");
// check_view() of a blocks table kept outside the header (incbin) is not a constant
// expression: main() checks the view at run time; the header static_asserts what it can.
static_assert(tern::detail::grid_consistent(policy::kGrid), "the compiled-in grid breaks the mirror contract");
static_assert(policy::kSpecHash == cfg::kSpecHash,
              "the image config (tern embedded config) and the policy header come from different specs");
static_assert(policy::kDims == cfg::kDims && cfg::Plant::kDims == static_cast<int>(cfg::kDims), "dimensions differ");
static_assert(cfg::kDelayTicks <= cfg::kMaxDelayTicks, "actuation delay too long");

constexpr uint32_t kDims = cfg::kDims;
constexpr double kTwoPi = 2.0 * tern::emb::kPi;
// SysTick reload for the control period (a 24-bit counter: rates down to ~1.5 Hz at 25 MHz).
constexpr uint64_t kReload64 = (cfg::kPeriodNs * TERN_SYSTICK_HZ + 500000000ull) / 1000000000ull;
static_assert(kReload64 >= 2 && kReload64 - 1 <= tern::emb::kSysTickMax, "control period does not fit SysTick");
constexpr uint32_t kReload = static_cast<uint32_t>(kReload64 - 1);
constexpr uint64_t kBudgetCounts = static_cast<uint64_t>(cfg::kBudgetS * TERN_SYSTICK_HZ + 0.5);
constexpr double kEncoderRes = cfg::kEncoderCounts ? kTwoPi / static_cast<double>(cfg::kEncoderCounts) : 0.0;
#ifdef TERN_IMAGE_FIXED_POINT
// The fixed-point path (`tern embedded config --fixed-point BITS`): the control task reads
// encoder counts and Q-format rates and its command is tern::fixed::lookup's; the float
// lookup of the state's float twin runs beside it and every step is compared.
constexpr uint32_t kFixedBits = TERN_IMAGE_FIXED_POINT;
static_assert(cfg::kEncoderCounts >= tern::fixed::kMinCounts, "the fixed-point path needs --encoder-counts");
#endif

struct LibM {
  static double sqrt(double x) { return ::sqrt(x); }
  static double log(double x) { return ::log(x); }
  static double cos(double x) { return ::cos(x); }
};

// ---------------------------------------------------------------------------------
// Firmware side: the control task.

// Execution time of a control step: SysTick counts since the current period began.
// Valid for steps shorter than a period (a longer one is a missed release anyway).
struct SysTickClock {
  uint32_t operator()() const noexcept { return kReload - systick->cvr; }
};
using Scheduler = tern::fw::FixedRateScheduler<SysTickClock>;

// Shared between the SysTick handler and the plant loop (one core; the flag hands
// the plant state over: the handler touches it only while g_plant_ready is set).
Scheduler* volatile g_scheduler = nullptr;
volatile bool g_plant_ready = false;
volatile uint32_t g_release = 0;     // SysTick releases in this trial
volatile uint32_t g_plant_late = 0;  // releases that found the plant not ready
double g_x[4];                       // the true plant state
float g_y[4];                        // the last sensor reading
float g_u = 0.0f;                    // torque the actuator applies now
float g_line[cfg::kMaxDelayTicks + 1];  // commands in flight (actuation delay)
uint32_t g_tick = 0;                 // control steps taken
tern::fw::Rng* g_noise = nullptr;
#ifdef TERN_IMAGE_FIXED_POINT
int32_t g_counts[4];                 // the reading in integer units
uint32_t g_fixed_mismatches = 0;     // steps where fixed and float lookups differed
tern::fw::Controller* g_controller = nullptr;
#endif

inline void barrier() { __asm__ volatile("" ::: "memory"); }

// ---------------------------------------------------------------------------------
// Plant side: sensors and actuator of the simulated plant (firmware_sim/host/src/sim.cpp).

void read_sensors(float* y) {
  for (uint32_t d = 0; d < kDims; ++d) {
    double v = g_x[d];
    if (cfg::kAngle[d]) {
      v = tern::emb::wrap_two_pi(v);
      if constexpr (cfg::kNoiseAngle > 0) v = tern::emb::wrap_two_pi(v + cfg::kNoiseAngle * g_noise->normal<LibM>());
#ifdef TERN_IMAGE_FIXED_POINT
      {  // as firmware_sim/host/src/sim.cpp: the count of the reading, and its float twin
        const double c = floor(v / kEncoderRes), top = static_cast<double>(cfg::kEncoderCounts - 1u);
        g_counts[d] = static_cast<int32_t>(c < top ? c : top);
      }
#endif
      if constexpr (kEncoderRes > 0) v = tern::emb::wrap_two_pi(floor(v / kEncoderRes) * kEncoderRes);
    } else if constexpr (cfg::kNoiseVelocity > 0) {
      v += cfg::kNoiseVelocity * g_noise->normal<LibM>();
    }
    y[d] = static_cast<float>(v);
#ifdef TERN_IMAGE_FIXED_POINT
    if (cfg::kAngle[d]) {
      y[d] = tern::fixed::angle_of_counts(g_counts[d], cfg::kEncoderCounts);
    } else {
      double q = round(v * static_cast<double>(1u << kFixedBits));
      q = q < -2147483648.0 ? -2147483648.0 : (q > 2147483647.0 ? 2147483647.0 : q);
      g_counts[d] = static_cast<int32_t>(q);
      y[d] = tern::fixed::rate_of_q(g_counts[d], kFixedBits);
    }
#endif
  }
}

void write_torque(float command) {
  constexpr uint32_t n = cfg::kMaxDelayTicks + 1;
  g_line[g_tick % n] = command;
  g_u = g_tick >= cfg::kDelayTicks ? g_line[(g_tick - cfg::kDelayTicks) % n] : 0.0f;
  ++g_tick;
}

}  // namespace

// The control task: one release per SysTick.
extern "C" void SysTick_Handler(void) {
  Scheduler* s = g_scheduler;
  if (s == nullptr) return;
  const uint64_t now_ns = static_cast<uint64_t>(g_release) * cfg::kPeriodNs;
  g_release = g_release + 1;
  if (!g_plant_ready) {  // the plant loop did not finish the period in time
    g_plant_late = g_plant_late + 1;
    return;
  }
  barrier();
  read_sensors(g_y);
  float command = 0.0f;
  s->poll(now_ns, g_y, &command);
#ifdef TERN_IMAGE_FIXED_POINT
  {
    const tern::Action a = tern::fixed::lookup<policy::kView, cfg::kEncoderCounts, kFixedBits>(g_counts);
    const tern::Action b = g_controller->last_action();
    uint32_t ab = 0, bb = 0;
    __builtin_memcpy(&ab, &a.torque, 4);
    __builtin_memcpy(&bb, &b.torque, 4);
    if (a.sign != b.sign || ab != bb || a.status != b.status) g_fixed_mismatches = g_fixed_mismatches + 1;
    command = a.torque;
  }
#endif
  write_torque(command);
  barrier();
  g_plant_ready = false;
}

namespace {

struct TrialResult {
  double x0[4] = {0, 0, 0, 0}, x_end[4] = {0, 0, 0, 0};
  bool start_in_goal = false, success = false, height_only = false, hold = false;
  double t_goal = -1, t_height = -1;
  uint32_t ticks = 0, invalid = 0, clamped = 0, reserved = 0, missed = 0, overruns = 0;
  uint64_t max_step = 0;
};

// Waits until the control task has taken the plant's state (WFI with interrupts
// masked, so that a tick between the test and the WFI still wakes it).
void hand_over_and_wait() {
  barrier();
  g_plant_ready = true;
  tern::emb::irq_disable();
  while (g_plant_ready) {
    tern::emb::wait_for_interrupt();
    tern::emb::irq_enable();
    tern::emb::irq_disable();
  }
  tern::emb::irq_enable();
  barrier();
}

// The plant model, configured from the spec's values by its own declaration.
cfg::Plant make_plant() {
  cfg::Plant p{};
  tern::plants::configure(p, cfg::kPlantValues, cfg::kPlantValueCount);
  return p;
}

template <class P>
double tip_height_of(const P& p, const double* x) {
  if constexpr (tern::plants::has_tip_height<P>) return p.tip_height(x);
  else return (void)p, (void)x, 0.0;
}

// One plant step of h: the model's own step (a discrete plant) or RK4 (continuous).
template <class P>
void advance(const P& p, double* x, double u, double h) {
  if constexpr (tern::plants::is_discrete<P>) p.step(x, u, h);
  else tern::emb::rk4(p, x, u, h);
}

TrialResult run_trial(uint32_t index) {
  const cfg::Plant plant = make_plant();  // per trial: no guarded static
  TrialResult r;
  tern::fw::Rng init(cfg::kSeed, index, 0), noise(cfg::kSeed, index, 1);
  for (uint32_t d = 0; d < 4; ++d) g_x[d] = 0.0;
  for (uint32_t d = 0; d < kDims; ++d) {
    const double lo = cfg::kInitLo[d], hi = cfg::kInitHi[d];
    g_x[d] = lo == hi ? lo : lo + (hi - lo) * init.uniform();
    r.x0[d] = g_x[d];
  }

  tern::fw::Controller controller = tern::fw::Controller::compiled<policy::kView, cfg::kLookup>();
  Scheduler scheduler(controller, cfg::kPeriodNs, kBudgetCounts, SysTickClock{});
#ifdef TERN_IMAGE_FIXED_POINT
  g_controller = &controller;
#endif
  for (float& c : g_line) c = 0.0f;
  g_u = 0.0f;
  g_tick = 0;
  g_release = 0;
  g_noise = &noise;
  for (float& v : g_y) v = 0.0f;

  auto note = [&](double t, const double* xs) {
    const bool in = plant.in_goal(xs);
    if (in && !r.success) r.success = true, r.t_goal = t, r.hold = cfg::kHasHold;
    if (cfg::kHasHeight && !r.height_only && tip_height_of(plant, xs) >= cfg::kHeight) r.height_only = true, r.t_height = t;
    if (cfg::kHasHold && r.success && fabs(tern::emb::wrap_pi(xs[cfg::kHoldAxis] - tern::emb::kPi)) > cfg::kHoldAngle)
      r.hold = false;
    return in;
  };
  r.start_in_goal = note(0.0, g_x);

  // Start the time base: a SysTick interrupt every control period.
  g_plant_ready = false;
  g_scheduler = &scheduler;
  systick->csr = 0u;
  systick->rvr = kReload;
  systick->cvr = 0u;
  systick->csr = tern::emb::kSysTickEnable | tern::emb::kSysTickInt | tern::emb::kSysTickCoreClock;

  double x[4];
  for (uint64_t step = 0; step < cfg::kSteps; ++step) {
    if (step % cfg::kPerTick == 0) hand_over_and_wait();  // release: the control task reads x, sets u
    for (uint32_t d = 0; d < 4; ++d) x[d] = g_x[d];
    advance(plant, x, static_cast<double>(g_u), cfg::kH);
    for (uint32_t d = 0; d < kDims; ++d)
      if (cfg::kSaturate[d]) x[d] = x[d] < cfg::kClipLo[d] ? cfg::kClipLo[d] : (x[d] > cfg::kClipHi[d] ? cfg::kClipHi[d] : x[d]);
    for (uint32_t d = 0; d < 4; ++d) g_x[d] = x[d];
    note(static_cast<double>(step + 1) * cfg::kH, x);
  }
  systick->csr = 0u;
  g_scheduler = nullptr;

  for (uint32_t d = 0; d < kDims; ++d) r.x_end[d] = g_x[d];
  r.ticks = controller.steps();
  r.invalid = controller.invalid_inputs();
  r.clamped = controller.clamped_inputs();
  r.reserved = controller.reserved_codes();
  const tern::fw::SchedulerStats& st = scheduler.stats();
  r.missed = st.missed_releases;
  r.overruns = st.overruns;
  r.max_step = st.max_step;
  return r;
}

void put_doubles(const double* v) {
  for (uint32_t d = 0; d < kDims; ++d) {
    if (d) sh_puts(",");
    sh_putbits(v[d]);
  }
}

void put_time(double t) {
  if (t < 0) sh_puts("-");
  else sh_putbits(t);
}

void print_trial(uint32_t i, const TrialResult& r) {
  sh_puts("@trial i=");
  sh_putu(i);
  sh_puts(" x0=");
  put_doubles(r.x0);
  sh_puts(" success=");
  sh_putu(r.success);
  sh_puts(" t_goal=");
  put_time(r.t_goal);
  sh_puts(" height=");
  sh_putu(r.height_only);
  sh_puts(" t_height=");
  put_time(r.t_height);
  sh_puts(" hold=");
  sh_putu(r.hold);
  sh_puts(" start=");
  sh_putu(r.start_in_goal);
  sh_puts(" steps=");
  sh_putu(r.ticks);
  sh_puts(" clamped=");
  sh_putu(r.clamped);
  sh_puts(" invalid=");
  sh_putu(r.invalid);
  sh_puts(" reserved=");
  sh_putu(r.reserved);
  sh_puts(" missed=");
  sh_putu(r.missed);
  sh_puts(" overruns=");
  sh_putu(r.overruns);
  sh_puts(" max_step=");
  sh_putu64(r.max_step);
  sh_puts(" end=");
  put_doubles(r.x_end);
  sh_puts(" # t_goal ");
  if (r.success) sh_putfix(r.t_goal, 3);
  else sh_puts("-");
  sh_puts(" end ");
  for (uint32_t d = 0; d < kDims; ++d) {
    if (d) sh_puts(",");
    sh_putfix(r.x_end[d], 4);
  }
  sh_puts("\n");
}

// FNV-1a over the compiled-in table: the host checks it is the table it simulates.
uint32_t table_fnv1a() { return tern::fnv1a32(policy::kView.table, policy::kView.table_bytes); }

}  // namespace

int main() {
  if (tern::check_view(policy::kView) != tern::Status::ok) {
    sh_puts("@fault the compiled-in policy fails tern::check_view\n");
    return 2;
  }
  // The control task at the lowest priority: nothing else runs here.
  *tern::emb::shpr3 = (*tern::emb::shpr3 & 0x00FFFFFFu) | (0xFFu << 24);
  sh_puts("@image board=" TERN_BOARD_NAME " cpu=" TERN_CPU_NAME " policy=");
  sh_puts(policy::kName);
  sh_puts(" spec_hash=");
  sh_puthex64(policy::kSpecHash);
  sh_puts(" nodes=");
  sh_putu(policy::kNodes);
  sh_puts(" table_bytes=");
  sh_putu(policy::kView.table_bytes);
  sh_puts(" table_fnv1a=");
  sh_puthex32(table_fnv1a());
  sh_puts(" trials=");
  sh_putu(cfg::kTrials);
  sh_puts(" seed=");
  sh_putu64(cfg::kSeed);
  sh_puts(" lookup=");
  sh_puts(cfg::kLookup == tern::LookupMode::vote ? "vote" : "nearest");
  sh_puts(" period_ns=");
  sh_putu64(cfg::kPeriodNs);
  sh_puts(" systick_reload=");
  sh_putu(kReload);
  sh_puts(" plant_steps=");
  sh_putu64(cfg::kSteps);
  sh_puts("\n");

  uint32_t successes = 0, holds = 0, missed = 0, overruns = 0;
  uint64_t ticks = 0, max_step = 0;
  for (uint32_t i = 0; i < cfg::kTrials; ++i) {
    const TrialResult r = run_trial(i);
    print_trial(i, r);
    successes += r.success;
    holds += r.hold;
    missed += r.missed;
    overruns += r.overruns;
    ticks += r.ticks;
    if (r.max_step > max_step) max_step = r.max_step;
  }
  const uint32_t late = g_plant_late;
#ifdef TERN_IMAGE_FIXED_POINT
  sh_puts("@fixed counts_per_rev=");
  sh_putu(cfg::kEncoderCounts);
  sh_puts(" rate_frac_bits=");
  sh_putu(kFixedBits);
  sh_puts(" steps=");
  sh_putu64(ticks);
  sh_puts(" mismatches=");
  sh_putu(g_fixed_mismatches);
  sh_puts("\n");
#endif
  sh_puts("@summary trials=");
  sh_putu(cfg::kTrials);
  sh_puts(" successes=");
  sh_putu(successes);
  sh_puts(" holds=");
  sh_putu(holds);
  sh_puts(" control_steps=");
  sh_putu64(ticks);
  sh_puts(" missed_releases=");
  sh_putu(missed);
  sh_puts(" overruns=");
  sh_putu(overruns);
  sh_puts(" plant_late=");
  sh_putu(late);
  sh_puts(" max_step_counts=");
  sh_putu64(max_step);
  sh_puts(" systick_hz=");
  sh_putu(TERN_SYSTICK_HZ);
  sh_puts(" stack_peak=");
  sh_putu(tern_stack_peak());
  sh_puts(" stack_size=");
  sh_putu(tern_stack_size());
  sh_puts(" heap=0\n");
  const bool real_time = late == 0 && missed == 0;
  sh_puts(real_time ? "@done ok\n" : "@done real-time contract broken (late plant or missed releases)\n");
  return real_time ? 0 : 1;
}
