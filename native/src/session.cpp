// The native FRI client session (see session.hpp).
#include "lbrtrack/session.hpp"

#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <stdexcept>

namespace lbrtrack {

namespace {
constexpr int kIdle = 0, kWait = 3, kActive = 4;
constexpr int kPosition = 1, kWrench = 2, kTorque = 3;
constexpr double kTwoPi = 6.283185307179586;
const double kZeroWrench[6] = {0, 0, 0, 0, 0, 0};

bool commanding(int s) { return s == kWait || s == kActive; }

// Serial-number order of 32-bit sequence counters: a is newer than b.
bool newer(uint32_t a, uint32_t b) {
  uint32_t d = a - b;
  return d != 0 && d < (1u << 31);
}
}  // namespace

int64_t monotonic_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

namespace {
// The session's cycle, checked against the FRI command mode the session asks for.
Cycle checked_cycle(const SessionConfig& cfg, int mode) {
  Cycle c = make_cycle(mode);
  bool position = is_position_cycle(mode);
  if (position != (cfg.command_mode == kPosition) ||
      (!position && cfg.command_mode != kTorque))
    throw std::invalid_argument(
        std::string("cycle mode ") + kCycleModeCodes[mode].name +
        (position ? " needs the POSITION command mode" : " needs the TORQUE command mode"));
  return c;
}
}  // namespace

Session::Session(const SessionConfig& cfg, std::size_t log_capacity_pow2, int mode)
    : cycle_state(checked_cycle(cfg, mode)),
      cyc(cycle_base(cycle_state)),
      arm(arm_cycle(cycle_state)),
      log(log_capacity_pow2),
      cfg_(cfg) {
  guard.lim = cfg.guard;
  check.lim = &guard.lim;
  cyc.log = &log;
  cyc.desired.slot = &target;
  if (arm)
    for (int i = 1; i < kJoints; ++i) arm->arm_desired[i].slot = &arm_targets[i];
  for (int i = 0; i < kJoints; ++i) {
    a_arm_est[i].store(0.0);
    a_arm_des[i].store(0.0);
  }
}

Session::~Session() {
  stop();
  join();
  close();
}

void Session::open() {
  if (fd_ >= 0) return;
  int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
  sockaddr_in local{};
  local.sin_family = AF_INET;
  local.sin_port = htons(uint16_t(cfg_.port));
  if (inet_pton(AF_INET, cfg_.bind_host.c_str(), &local.sin_addr) != 1) {
    ::close(fd);
    throw std::runtime_error("bind host '" + cfg_.bind_host + "' is not an IPv4 address");
  }
  if (::bind(fd, reinterpret_cast<sockaddr*>(&local), sizeof local) != 0) {
    std::string why = std::strerror(errno);
    ::close(fd);
    throw std::runtime_error("cannot bind " + cfg_.bind_host + ":" + std::to_string(cfg_.port) +
                             ": " + why);
  }
  if (cfg_.connect_robot) {
    sockaddr_in robot{};
    robot.sin_family = AF_INET;
    robot.sin_port = htons(uint16_t(cfg_.robot_port));
    if (inet_pton(AF_INET, cfg_.robot_ip.c_str(), &robot.sin_addr) != 1 ||
        ::connect(fd, reinterpret_cast<sockaddr*>(&robot), sizeof robot) != 0) {
      std::string why = std::strerror(errno);
      ::close(fd);
      throw std::runtime_error("cannot connect to the robot " + cfg_.robot_ip + ":" +
                               std::to_string(cfg_.robot_port) + ": " + why);
    }
  }
  fd_ = fd;
}

int Session::local_port() const {
  if (fd_ < 0) return -1;
  sockaddr_in a{};
  socklen_t n = sizeof a;
  getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &n);
  return ntohs(a.sin_port);
}

void Session::close() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
}

void Session::start() {
  if (running_.load()) return;
  open();
  stop_.store(false);
  end_.store(kRunning);
  running_.store(true);
  thread_ = std::thread([this] { loop(); });
}

void Session::stop() { stop_.store(true); }

void Session::join() {
  if (thread_.joinable()) thread_.join();
}

void Session::apply_realtime() {
  if (cfg_.mlock) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0)
      rt.mlocked = true;
    else
      rt.notes += std::string("mlockall refused: ") + std::strerror(errno) + "; ";
  }
  if (!cfg_.cpus.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    for (int c : cfg_.cpus)
      if (c >= 0 && c < CPU_SETSIZE) CPU_SET(c, &set);
    int e = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    if (e == 0)
      rt.affinity = true;
    else
      rt.notes += std::string("CPU affinity refused: ") + std::strerror(e) + "; ";
  }
  if (cfg_.fifo_priority > 0) {
    sched_param p{};
    p.sched_priority = cfg_.fifo_priority;
    int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
    if (e == 0)
      rt.fifo = true;
    else
      rt.notes += std::string("SCHED_FIFO refused: ") + std::strerror(e) + "; ";
  }
  rt.busy_poll = cfg_.busy_poll;
}

double Session::local_clock() const {
  if (cfg_.robot_clock) return t + cfg_.clock_offset;
  return double(monotonic_ns()) * 1e-9;
}

void Session::publish_snapshot() {
  a_t.store(cyc.snap_t, std::memory_order_relaxed);
  a_t_active.store(cyc.t_active, std::memory_order_relaxed);
  a_est.store(cyc.snap_est, std::memory_order_relaxed);
  a_des.store(cyc.snap_des, std::memory_order_relaxed);
  a_tau.store(cyc.snap_tau, std::memory_order_relaxed);
  a_state.store(session_state, std::memory_order_relaxed);
  a_quality.store(cyc.snap_quality, std::memory_order_relaxed);
  a_fault.store(cyc.snap_fault, std::memory_order_relaxed);
  a_target.store(cyc.desired.status, std::memory_order_relaxed);
  if (arm)
    for (int i = 0; i < kJoints; ++i) {
      a_arm_est[i].store(arm->arm_est[i], std::memory_order_relaxed);
      a_arm_des[i].store(arm->arm_des[i], std::memory_order_relaxed);
    }
  a_anchors.store(cyc.anchors, std::memory_order_relaxed);
  a_active_cycles.store(cyc.active_cycles, std::memory_order_relaxed);
  a_saturated.store(cyc.wd.saturated_cycles, std::memory_order_relaxed);
  a_wd_trips.store(cyc.wd.trips, std::memory_order_relaxed);
  a_wd_reason.store(cyc.wd.reason, std::memory_order_relaxed);
  a_sent.store(stats.sent, std::memory_order_relaxed);
  a_late.store(stats.late, std::memory_order_relaxed);
  a_missed.store(stats.missed, std::memory_order_relaxed);
  a_latency_count.store(stats.latency.count, std::memory_order_relaxed);
  a_latency_total_ns.store(stats.latency.total_ns, std::memory_order_relaxed);
  a_latency_max_ns.store(stats.latency.max_ns, std::memory_order_relaxed);
  a_accepted.store(stats.accepted, std::memory_order_release);
}

// A received datagram: validate; the newest valid one (by sequence counter) of the batch
// becomes current, the others count as stale. True if it became current.
bool Session::take(const uint8_t* data, std::size_t n, int64_t now, int64_t& t_recv) {
  int r = decode_monitoring(data, n, cfg_.version, scratch_);
  if (r != kOk) {
    stats.rejected[r] += 1;
    return false;
  }
  if (t_recv >= 0) {
    stats.skipped_stale += 1;
    if (!newer(scratch_.sequence_counter, cur_.sequence_counter)) return false;
  }
  std::swap(cur_, scratch_);
  t_recv = now;
  return true;
}

void Session::prefill(int mode) {
  if (mode == kTorque) {
    for (int i = 0; i < kJoints; ++i) cmd_q[i] = theta_m[i];
    double a = cfg_.dither_rad;
    if (a > 0.0) {
      double d = a * std::sin(kTwoPi * cfg_.dither_hz * t);
      for (int i = 0; i < kJoints; ++i) cmd_q[i] += d;
    }
    for (int i = 0; i < kJoints; ++i) cmd_tau[i] = 0.0;
  } else {
    // the command the robot holds within a commanding period, else the motion's base
    const double* src = position_sent_ ? guard.q_prev : (has_ipo_ ? ipo_ : theta_m);
    for (int i = 0; i < kJoints; ++i) cmd_q[i] = src[i];
  }
}

bool Session::plausible(const Monitoring& m, uint32_t delta) {
  const double lq = cfg_.max_abs_position, lt = cfg_.max_abs_torque;
  for (int i = 0; i < kJoints; ++i) {
    if (m.mjp.v[i] > lq || m.mjp.v[i] < -lq) return false;
    if (m.mt.v[i] > lt || m.mt.v[i] < -lt) return false;
    if (m.has_ct && (m.ct.v[i] > lt || m.ct.v[i] < -lt)) return false;
  }
  bool jump = has_last_seq_ && delta > uint32_t(cfg_.max_jump);
  bool skipped_wait = m.session_state == kActive && (prev_state_ == 1 || prev_state_ == 2);
  bool closed_commanding =
      m.session_state == kIdle && (prev_state_ == kWait || prev_state_ == kActive);
  if (!(jump || skipped_wait || closed_commanding)) {
    has_suspect_ = false;
    suspect_count_ = 0;
    return true;
  }
  uint32_t seq = m.sequence_counter;
  if (has_suspect_ && seq == suspect_seq_ + 1u)
    suspect_count_ += 1;
  else
    suspect_count_ = 1;
  has_suspect_ = true;
  suspect_seq_ = seq;
  if (suspect_count_ < cfg_.confirm) return false;
  has_suspect_ = false;
  suspect_count_ = 0;
  return true;
}

void Session::resync_all() {
  stats.resyncs += 1;
  need_resync_ = false;
  rm_count_ = 1 << 30;
  guard.anchor_torque(has_commanded_ ? commanded_ : nullptr, has_sent_ ? t - t_sent_ : -1.0,
                      tau_J);
  if (!position_sent_) guard.anchor_position(has_ipo_ ? ipo_ : theta_m);
}

std::size_t Session::cycle(int64_t t_recv, uint8_t* reply) {
  if (ended_implausible_) return 0;  // commanding ended: nothing is answered any more
  const Monitoring& m = cur_;
  uint32_t seq = m.sequence_counter;
  double period = (m.send_period_ms.has && m.send_period_ms.v) ? double(m.send_period_ms.v) * 1e-3
                                                               : cfg_.default_send_period_s;
  period_ = period;
  bool gap = need_resync_;
  uint32_t delta;
  if (!has_last_seq_) {
    delta = 1;
    gap = true;
  } else {
    delta = seq - last_seq_;
    if (delta == 0 || delta >= uint32_t(0u - uint32_t(kReorderWindow))) {
      stats.skipped_stale += 1;
      return 0;
    }
  }
  if (!plausible(m, delta)) {
    stats.implausible += 1;
    return 0;
  }
  if (has_last_seq_) {
    uint32_t raw = delta;
    if (raw > uint32_t(cfg_.max_jump)) {
      delta = 1;  // a confirmed restart or outage: robot time advances one period
      gap = true;
      check.reset();  // the arm may be anywhere: start the plausibility afresh
    } else if (int64_t(raw) - 1 > cfg_.max_missed) {
      gap = true;
      check.jumped();  // confirmed only by samples from the jump on
    }
    if (double(t_recv - last_accept_ns_) > cfg_.gap_timeout_s * 1e9) gap = true;
    if (raw < (1u << 31)) stats.missed += raw - 1;
    if (!gap) stats.period.record(t_recv - last_recv_ns_);
  }
  stats.accepted += 1;
  has_last_seq_ = true;
  last_seq_ = seq;
  last_recv_ns_ = t_recv;
  last_accept_ns_ = t_recv;
  t += double(delta) * period;
  int state = m.session_state;
  session_state = state;
  int rm = (m.receive_multiplier.has && m.receive_multiplier.v > 0) ? int(m.receive_multiplier.v)
                                                                    : 1;
  ccm_ = m.client_command_mode.has ? int(m.client_command_mode.v) : -1;
  stats.quality[m.quality] += 1;
  stats.state[state] += 1;
  bool measured_ok = check.check(t, m.mjp.v, m.mt.v);
  if (measured_ok) {
    for (int i = 0; i < kJoints; ++i) {
      theta_m[i] = m.mjp.v[i];
      tau_J[i] = cfg_.torque_sign == 1.0 ? m.mt.v[i] : -m.mt.v[i];
    }
  } else {
    stats.measurement_held += 1;
    if (check.implausible_run > cfg_.max_implausible_run) {
      ended_implausible_ = true;
      end_kind_ = 1;
      return 0;
    }
  }
  if (check.plausible_run >= cfg_.confirm) {
    unconfirmed_run_ = 0;
  } else if (++unconfirmed_run_ > cfg_.max_unconfirmed_run) {
    ended_implausible_ = true;  // never confirmed: no state to act on
    end_kind_ = 2;
    return 0;
  }
  has_ipo_ = m.has_ipo;
  if (has_ipo_) std::copy(m.ipo.v, m.ipo.v + kJoints, ipo_);
  has_commanded_ = m.has_ct;
  if (has_commanded_) std::copy(m.ct.v, m.ct.v + kJoints, commanded_);

  CycleInput in;
  in.t = t;
  in.send_period_s = period;
  in.session_state = state;
  in.quality = m.quality;
  in.theta_m = theta_m;
  in.tau_J = tau_J;
  in.commanded = has_commanded_ ? commanded_ : nullptr;
  in.ipo = has_ipo_ ? ipo_ : nullptr;
  in.confirmed = check.plausible_run >= cfg_.confirm;
  in.anchor = guard.tau_prev;

  bool is_cmd = commanding(state);
  if (state != prev_state_) {
    int previous = prev_state_;
    prev_state_ = state;
    if (is_cmd && !commanding(previous)) gap = true;
    if (state == kActive) cyc.on_active();
  }
  if (gap) {
    resync_all();
    visit_cycle(cycle_state, [&](auto& c) { c.resync(in); });
  }
  if (state == kIdle) return 0;
  rm_count_ += 1;
  bool do_reply = rm_count_ >= rm;
  if (do_reply) rm_count_ = 0;
  CommandOut out;
  double local = local_clock();
  if (is_cmd) {
    int mode = ccm_;
    prefill(mode);
    if (mode == cfg_.command_mode) {
      if (state == kActive)
        visit_cycle(cycle_state, [&](auto& c) { c.command(in, local, cmd_tau, cmd_q); });
      else
        visit_cycle(cycle_state, [&](auto& c) { c.idle(in, local); });
    } else {
      stats.mode_mismatch += 1;
    }
    if (!do_reply) return 0;
    double dt = period * rm;
    if (mode == kTorque) {
      guard.torque(cmd_tau, dt, tau_J);
      guard.position_offset(cmd_q, theta_m);
      if (state == kActive && mode == cfg_.command_mode)
        visit_cycle(cycle_state, [&](auto& c) { c.sent(t, cmd_tau); });
      out.joint_position = cmd_q;
      out.joint_torque = cmd_tau;
    } else {
      guard.position_step(cmd_q, dt);
      position_sent_ = true;
      out.joint_position = cmd_q;
    }
    out.wrench = mode == kWrench ? kZeroWrench : nullptr;
    cyc.record_sent(mode == kTorque ? cmd_tau[0] : 0.0);
  } else {
    position_sent_ = false;
    visit_cycle(cycle_state, [&](auto& c) { c.idle(in, local); });
    if (is_1x(cfg_.version) && m.has_cjp) out.joint_position = m.cjp.v;
  }
  if (!do_reply) return 0;
  out.sequence_counter = seq_;
  out.reflected_sequence_counter = seq;
  std::size_t n = encode_command(out, cfg_.version, reply);
  if (n == 0) {
    stats.encode_errors += 1;
    return 0;
  }
  has_sent_ = true;
  t_sent_ = t;
  return n;
}

std::size_t Session::process(const uint8_t* data, std::size_t n, int64_t t_recv_ns,
                             uint8_t* reply) {
  stats.received += 1;
  int64_t t_recv = -1;
  if (!take(data, n, t_recv_ns, t_recv)) return 0;
  std::size_t k = cycle(t_recv, reply);
  cyc.flush();
  if (k) {
    stats.sent += 1;
    seq_ += 1;
  }
  publish_snapshot();
  return k;
}

void Session::loop() {
  apply_realtime();
  int reason = kStopped;
  while (!stop_.load(std::memory_order_relaxed)) {
    int r = step(cfg_.busy_poll ? 0 : 10);
    if (r > kRunning) {
      reason = r;
      break;
    }
  }
  end_.store(reason);
  running_.store(false);
}

int Session::step(int timeout_ms) {
  pollfd pfd{fd_, POLLIN, 0};
  sockaddr_in robot{};
  robot.sin_family = AF_INET;
  inet_pton(AF_INET, cfg_.robot_ip.c_str(), &robot.sin_addr);
  const uint16_t robot_port = htons(uint16_t(cfg_.robot_port));
  robot.sin_port = robot_port;
  if (timeout_ms > 0) {
    int pr = ::poll(&pfd, 1, timeout_ms);
    if (pr <= 0) return -1;
  }
  int64_t t_recv = -1;
  while (true) {
    sockaddr_in from{};
    socklen_t flen = sizeof from;
    ssize_t k = ::recvfrom(fd_, rx_, sizeof rx_, MSG_DONTWAIT,
                           reinterpret_cast<sockaddr*>(&from), &flen);
    if (k < 0) {
      if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) stats.send_errors += 1;
      break;
    }
    int64_t now = monotonic_ns();
    stats.received += 1;
    if (!cfg_.connect_robot &&
        (from.sin_addr.s_addr != robot.sin_addr.s_addr || from.sin_port != robot_port)) {
      stats.foreign += 1;
      continue;
    }
    // a datagram longer than the buffer is cut: it cannot be valid (size check)
    std::size_t len = std::size_t(k) > kMaxDatagram ? kMaxDatagram + 1 : std::size_t(k);
    take(rx_, len, now, t_recv);
  }
  if (t_recv < 0) return -1;
  a_last_rx_ns.store(t_recv, std::memory_order_relaxed);
  std::size_t n = cycle(t_recv, tx_);
  cyc.flush();
  if (n) {
    ssize_t s = cfg_.connect_robot
                    ? ::send(fd_, tx_, n, 0)
                    : ::sendto(fd_, tx_, n, 0, reinterpret_cast<sockaddr*>(&robot), sizeof robot);
    if (s < 0) {
      stats.send_errors += 1;
    } else {
      int64_t latency = monotonic_ns() - t_recv;
      stats.latency.record(latency);
      stats.sent += 1;
      if (double(latency) > period_ * 1e9) stats.late += 1;
      seq_ += 1;
    }
  }
  publish_snapshot();
  if (cfg_.pace) {
    int64_t now = monotonic_ns();
    if (wall0_ < 0) {
      wall0_ = now;
      robot0_ = t;
    }
    double lead = (t - robot0_) - double(now - wall0_) * 1e-9;
    if (lead > 2e-4) {
      timespec ts{time_t(lead), long((lead - std::floor(lead)) * 1e9)};
      nanosleep(&ts, nullptr);
    }
  }
  if (ended_implausible_) return kEndImplausible;
  if (!std::isnan(cyc.t_active)) ever_active_ = true;
  if (cyc.wd.reason) return kEndWatchdog;
  if (cfg_.run_s >= 0.0 && !std::isnan(cyc.t_active) && cyc.elapsed() >= cfg_.run_s) return kDone;
  if (cfg_.end_on_idle && session_state == kIdle && ever_active_) return kEndIdle;
  if (visit_cycle(cycle_state, [](const auto& c) { return c.done(); })) return kDone;
  if (cfg_.end_on_dropout && ever_active_ && session_state < kWait) return kEndDropout;
  return kRunning;
}

}  // namespace lbrtrack
