// The native FRI client session (lbrtrack.fri.client.FriSession with the tracking client of
// lbrtrack.live.client behind its hooks), run in its own thread without the GIL:
// socket -> newest valid datagram of the batch -> sequence/gap/resync logic -> session state
// -> receive multiplier -> the command mode's cycle (cycles.hpp) -> command guard -> encode ->
// reply, with the
// statistics and latency/period histograms of lbrtrack.fri.stats. Nothing is allocated per
// cycle. `process()` runs the same cycle on a given datagram without a socket (lockstep tests).
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "lbrtrack/codec.hpp"
#include "lbrtrack/cycles.hpp"
#include "lbrtrack/guard.hpp"
#include "lbrtrack/tracking.hpp"

namespace lbrtrack {

constexpr int kReorderWindow = 8;

struct Histogram {
  int64_t bin_ns;
  std::vector<uint64_t> counts;  // n_bins + 1 (overflow), allocated once
  uint64_t count = 0;
  int64_t total_ns = 0, max_ns = 0, min_ns = -1;
  Histogram(int64_t bin, int n_bins) : bin_ns(bin), counts(std::size_t(n_bins) + 1, 0) {}
  void record(int64_t ns) {
    if (ns < 0) ns = 0;
    int64_t i = ns / bin_ns;
    int64_t last = int64_t(counts.size()) - 1;
    if (i > last) i = last;
    counts[std::size_t(i)] += 1;
    count += 1;
    total_ns += ns;
    if (ns > max_ns) max_ns = ns;
    if (min_ns < 0 || ns < min_ns) min_ns = ns;
  }
};

struct Stats {
  Histogram period{10000, 2000};
  Histogram latency{5000, 2000};
  uint64_t received = 0, accepted = 0, sent = 0, late = 0, missed = 0, skipped_stale = 0,
           resyncs = 0, foreign = 0, hook_errors = 0, encode_errors = 0, send_errors = 0,
           mode_mismatch = 0, implausible = 0, measurement_held = 0;
  uint64_t rejected[kRejectCount] = {};
  uint64_t quality[4] = {};
  uint64_t state[5] = {};
};

struct SessionConfig {
  std::string robot_ip = "127.0.0.1";
  int robot_port = 30200;
  std::string bind_host = "0.0.0.0";
  int port = 30200;
  bool connect_robot = true;  // connect() the socket to the robot: the kernel drops others
  Version version = V1_14;
  int command_mode = 3;  // TORQUE 3 or POSITION 1
  double torque_sign = 1.0;
  int max_missed = 2;
  double gap_timeout_s = 0.1;
  double default_send_period_s = 1e-3;
  double dither_rad = 0.0, dither_hz = 0.15915494309189535;
  // plausibility (lbrtrack.fri.client.ClientConfig)
  int max_jump = 100;
  int confirm = 2;
  double max_abs_position = 3.5, max_abs_torque = 1000.0;
  int max_implausible_run = 5;  // more implausible measurements in a row end the session
  int max_unconfirmed_run = 50;  // more samples in a row without a confirmed state too
  GuardLimits guard{};
  // real-time options
  int fifo_priority = 0;  // 0 = off
  std::vector<int> cpus;
  bool mlock = false;
  bool busy_poll = false;
  // run control
  bool pace = false;         // keep robot time at the wall clock
  double run_s = -1.0;       // stop after this much robot time of commanding (< 0: never)
  bool end_on_idle = true;   // stop when the robot goes IDLE after commanding
  bool end_on_dropout = false;  // stop when the robot leaves COMMANDING_* after commanding
  bool robot_clock = false;  // the live target's local clock is robot time + clock_offset
  double clock_offset = 0.0;
};

// Why the native loop ended (0 while running): EndReason of the generated vocabulary.

struct RealtimeReport {
  bool fifo = false, affinity = false, mlocked = false, busy_poll = false;
  std::string notes;
};

class Session {
 public:
  // `mode`: a CycleMode (kMode*), fixed for the session's life; it must agree with
  // cfg.command_mode (position modes: POSITION, the others: TORQUE), else
  // std::invalid_argument.
  Session(const SessionConfig& cfg, std::size_t log_capacity_pow2, int mode);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  Cycle cycle_state;   // the mode's cycle (one type per command mode)
  CycleBase& cyc;      // its common part
  ArmCycle* arm;       // its seven-joint part (the arm modes), else null
  int mode() const { return int(cycle_state.index()); }
  TargetSlot target;              // A1's live target
  TargetSlot arm_targets[kJoints];  // A2-A7's (index 1..6) when the whole arm tracks
  LogRing log;
  Stats stats;
  Guard guard;
  MeasurementCheck check;
  RealtimeReport rt;

  // socket
  void open();  // bind (and connect); throws std::runtime_error with a message
  int local_port() const;
  void close();
  // thread
  void start();
  void stop();
  void join();
  bool running() const { return running_.load(); }
  int end_reason() const { return end_.load(); }
  bool ended_implausible() const { return ended_implausible_; }
  long unconfirmed_run() const { return unconfirmed_run_; }
  int end_kind() const { return end_kind_; }

  // One cycle from the socket on the caller's thread (a loop driven from outside, e.g. a
  // lockstep run whose targets follow robot time): waits up to `timeout_ms` for datagrams,
  // answers the newest valid one. Returns -1 when no cycle ran, kRunning (0) after a cycle,
  // or the EndReason the loop thread would end on.
  int step(int timeout_ms);

  // one datagram without the socket (lockstep tests): returns the reply length (0 = none)
  std::size_t process(const uint8_t* data, std::size_t n, int64_t t_recv_ns, uint8_t* reply);

  // snapshot for the Python side (written each cycle, read any time)
  std::atomic<double> a_t{0.0}, a_t_active{kNaN}, a_est{0.0}, a_des{0.0}, a_tau{0.0};
  std::atomic<int> a_state{0}, a_quality{0}, a_fault{0}, a_target{kTargetNotStarted};
  std::atomic<long> a_anchors{0}, a_active_cycles{0}, a_saturated{0}, a_wd_trips{0};
  std::atomic<int> a_wd_reason{0};
  std::atomic<uint64_t> a_accepted{0};
  // running totals for the status line (the histograms are read after the loop)
  std::atomic<uint64_t> a_sent{0}, a_late{0}, a_missed{0}, a_latency_count{0};
  std::atomic<int64_t> a_latency_total_ns{0}, a_latency_max_ns{0};
  std::atomic<int64_t> a_last_rx_ns{0};
  std::atomic<double> a_arm_est[kJoints], a_arm_des[kJoints];  // whole arm: eq. 3, targets

  // last accepted robot state (for inspection and tests)
  double theta_m[kJoints] = {}, tau_J[kJoints] = {};
  double cmd_q[kJoints] = {}, cmd_tau[kJoints] = {};
  double t = 0.0;
  int session_state = 0;

 private:
  void loop();
  void apply_realtime();
  bool take(const uint8_t* data, std::size_t n, int64_t now, int64_t& t_recv);
  std::size_t cycle(int64_t t_recv, uint8_t* reply);
  void prefill(int mode);
  void resync_all();
  double local_clock() const;
  void publish_snapshot();
  bool plausible(const Monitoring& m, uint32_t delta);

  SessionConfig cfg_;
  int fd_ = -1;
  std::thread thread_;
  std::atomic<bool> stop_{false}, running_{false};
  std::atomic<int> end_{kRunning};
  Monitoring cur_, scratch_;
  uint32_t seq_ = 0;
  bool has_last_seq_ = false;
  uint32_t last_seq_ = 0;
  int64_t last_recv_ns_ = 0, last_accept_ns_ = 0;
  int rm_count_ = 0;
  bool need_resync_ = true;
  int prev_state_ = 0;
  bool ever_active_ = false;
  bool has_sent_ = false, has_suspect_ = false;
  // a position command went out in this commanding period (fri.client._position_sent)
  bool position_sent_ = false;
  double t_sent_ = 0.0;
  uint32_t suspect_seq_ = 0;
  int suspect_count_ = 0;
  double commanded_[kJoints] = {}, ipo_[kJoints] = {};
  bool has_commanded_ = false, has_ipo_ = false;
  int ccm_ = -1;
  bool ended_implausible_ = false;
  long unconfirmed_run_ = 0;
  int end_kind_ = 0;  // 1: a run of implausible samples, 2: no confirmed state
  double period_ = 1e-3;  // the send period of the message being answered, s
  uint8_t rx_[kMaxDatagram + 64];
  uint8_t tx_[kMaxDatagram + 64];
  int64_t wall0_ = -1;
  double robot0_ = 0.0;
};

int64_t monotonic_ns();

}  // namespace lbrtrack
