// Python bindings of the native core (lbrtrack._core), nanobind.
//
// Configuration crosses once, before the loop starts (SessionConfig, ControllerConfig, the
// trajectory table); during the run Python only publishes live targets into the lock-free
// slot, reads the snapshot atomics and drains the log ring. The loop thread never takes the GIL.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <cstring>
#include <stdexcept>

#include "lbrtrack/codec.hpp"
#include "lbrtrack/controller.hpp"
#include "lbrtrack/session.hpp"

namespace nb = nanobind;
using namespace nb::literals;
using namespace lbrtrack;

void register_arm(nb::module_& m);  // native/src/arm.cpp: the coupled arm's sample

namespace {

// Seven links from a (7, 28) row list (lbrtrack.native.build.rigid_rows).
void links_from(const std::vector<double>& rows, rigid::Link* links) {
  if (rows.size() != std::size_t(kJoints) * 28)
    throw std::invalid_argument("rigid rows: expected 7 x 28 values");
  for (int i = 0; i < kJoints; ++i) links[i] = rigid::link_from_row(rows.data() + 28 * i);
}

Version version_of(int v) {
  if (v < 0 || v > 3) throw std::invalid_argument("version index must be 0..3");
  return Version(v);
}

nb::list list7(const double* x, int n = kJoints) {
  nb::list out;
  for (int i = 0; i < n; ++i) out.append(x[i]);
  return out;
}

nb::object opt(const Opt32& o) { return o.has ? nb::object(nb::int_(o.v)) : nb::none(); }

nb::dict monitoring_dict(const Monitoring& m, Version v) {
  nb::dict d;
  d["sequence_counter"] = m.sequence_counter;
  d["reflected_sequence_counter"] = m.reflected_sequence_counter;
  d["session_state"] = m.session_state;
  d["quality"] = m.quality;
  d["send_period_ms"] = opt(m.send_period_ms);
  d["receive_multiplier"] = opt(m.receive_multiplier);
  d["number_of_joints"] = opt(m.number_of_joints);
  d["safety_state"] = opt(m.safety_state);
  d["operation_mode"] = opt(m.operation_mode);
  d["control_mode"] = opt(m.control_mode);
  d["drive_state"] = m.drive_count ? nb::object(nb::list()) : nb::none();
  if (m.drive_count) {
    nb::list l;
    for (int i = 0; i < kJoints; ++i) l.append(m.drive_state[i]);
    d["drive_state"] = l;
  }
  d["measured_joint_position"] = list7(m.mjp.v);
  d["measured_torque"] = list7(m.mt.v);
  d["commanded_joint_position"] =
      (is_1x(v) && m.has_cjp) ? nb::object(list7(m.cjp.v)) : nb::none();
  d["commanded_torque"] = m.has_ct ? nb::object(list7(m.ct.v)) : nb::none();
  d["external_torque"] = m.has_et ? nb::object(list7(m.et.v)) : nb::none();
  d["external_force"] = (v == V2_7 && m.has_ef) ? nb::object(list7(m.ef.v, 6)) : nb::none();
  bool ts = v != V2_7 && m.has_ts;
  d["timestamp_sec"] = ts ? nb::object(nb::int_(m.timestamp_sec)) : nb::none();
  d["timestamp_nanosec"] = ts ? nb::object(nb::int_(m.timestamp_nanosec)) : nb::none();
  d["ipo_joint_position"] = m.has_ipo ? nb::object(list7(m.ipo.v)) : nb::none();
  d["client_command_mode"] = opt(m.client_command_mode);
  d["overlay_type"] = opt(m.overlay_type);
  d["tracking_performance"] =
      m.has_tp ? nb::object(nb::float_(m.tracking_performance)) : nb::none();
  d["n_requested_transformations"] = m.n_requested;
  d["n_read_io"] = v == V1_11 ? 0 : m.n_read_io;
  return d;
}

nb::dict histogram_dict(const Histogram& h) {
  nb::dict d;
  d["bin_ns"] = h.bin_ns;
  nb::list counts;
  for (auto c : h.counts) counts.append(c);
  d["counts"] = counts;
  d["count"] = h.count;
  d["total_ns"] = h.total_ns;
  d["max_ns"] = h.max_ns;
  d["min_ns"] = h.min_ns;
  return d;
}

void set_table(Session& s, nb::ndarray<const double, nb::shape<-1, 5>, nb::c_contig> table,
               double dt, double duration) {
  if (table.shape(0) < 1) throw std::invalid_argument("trajectory table needs at least one row");
  if (!(dt > 0.0)) throw std::invalid_argument("trajectory table spacing must be > 0 s");
  Desired& d = s.cyc.desired;
  d.live = false;
  d.rows = table.shape(0);
  d.table.assign(table.data(), table.data() + d.rows * 5);
  d.table_dt = dt;
  d.inv_table_dt = 1.0 / dt;
  d.duration = duration;
  d.q0 = d.table[0];
}

// The session's cycle as mode type T (std::invalid_argument naming `what` and the mode else).
template <class T>
T& mode_cycle(Session& s, const char* what) {
  T* c = std::get_if<T>(&s.cycle_state);
  if (!c)
    throw std::invalid_argument(std::string(what) + ": the session's mode is " +
                                kCycleModeCodes[s.mode()].name + ", not " +
                                kCycleModeCodes[T::kMode].name);
  return *c;
}

template <std::size_t N>
nb::dict codes(const NamedCode (&table)[N]) {
  nb::dict d;
  for (const auto& c : table) d[c.name] = c.value;
  return d;
}

}  // namespace

NB_MODULE(_core, m) {
  m.doc() = "lbrtrack native 1 kHz core: FRI codec, session loop, guard, controllers, log ring.";

  // the shared vocabulary this module was built with (src/lbrtrack/core/vocabulary.py)
  nb::list reasons;
  for (int r = 1; r < kRejectCount; ++r) reasons.append(reject_name(r));
  m.attr("REJECT_REASONS") = nb::tuple(reasons);
  m.attr("LOG_COLUMNS") = kLogColumns;
  nb::list log_names;
  for (int c = 0; c < kLogColumns; ++c) log_names.append(kLogColumnNames[c]);
  m.attr("LOG_NAMES") = nb::tuple(log_names);
  nb::dict vocabulary;
  vocabulary["LAW"] = codes(kLawCodes);
  vocabulary["FEEDFORWARD"] = codes(kFeedforwardCodes);
  vocabulary["WATCHDOG"] = codes(kWatchdogCodes);
  vocabulary["FRI_VERSION"] = codes(kFriVersionCodes);
  vocabulary["REJECT"] = codes(kRejectCodes);
  vocabulary["END_REASON"] = codes(kEndReasonCodes);
  vocabulary["FAULT"] = codes(kFaultCodes);
  vocabulary["TARGET"] = codes(kTargetCodes);
  vocabulary["LOG_COLUMNS"] = nb::tuple(log_names);
  vocabulary["ARM_FLAG"] = codes(kArmFlagCodes);
  vocabulary["CYCLE_MODE"] = codes(kCycleModeCodes);
  nb::list arm_constants;
  for (int c = 0; c < kArmCols; ++c) arm_constants.append(kArmConstantNames[c]);
  vocabulary["ARM_CONSTANTS"] = nb::tuple(arm_constants);
  m.attr("VOCABULARY") = vocabulary;
  register_arm(m);

  m.def(
      "decode_monitoring",
      [](nb::bytes data, int version) -> nb::tuple {
        Version v = version_of(version);
        Monitoring mon;
        int r = decode_monitoring(reinterpret_cast<const uint8_t*>(data.c_str()), data.size(), v,
                                  mon);
        if (r != kOk) return nb::make_tuple(reject_name(r), nb::none());
        return nb::make_tuple("ok", monitoring_dict(mon, v));
      },
      "datagram"_a, "version"_a,
      "Validate and decode a monitoring datagram: (reason, fields) with reason 'ok' or the "
      "rejection reason of lbrtrack.fri.protocol.");

  m.def(
      "encode_command",
      [](uint32_t seq, uint32_t refl, nb::object jp, nb::object jt, nb::object wrench,
         int version) -> nb::object {
        double q[kJoints], tau[kJoints], w[6];
        CommandOut c;
        c.sequence_counter = seq;
        c.reflected_sequence_counter = refl;
        auto fill = [](nb::object o, double* dst, std::size_t n) -> bool {
          if (o.is_none()) return false;
          nb::sequence s = nb::cast<nb::sequence>(o);
          if (nb::len(s) != n) throw std::invalid_argument("wrong number of values");
          for (std::size_t i = 0; i < n; ++i) dst[i] = nb::cast<double>(s[i]);
          return true;
        };
        if (fill(jp, q, kJoints)) c.joint_position = q;
        if (fill(jt, tau, kJoints)) c.joint_torque = tau;
        if (fill(wrench, w, 6)) c.wrench = w;
        uint8_t buf[kMaxDatagram + 64];
        std::size_t n = encode_command(c, version_of(version), buf);
        if (n == 0) return nb::none();
        return nb::bytes(reinterpret_cast<const char*>(buf), n);
      },
      "sequence_counter"_a, "reflected_sequence_counter"_a, "joint_position"_a.none(),
      "joint_torque"_a.none(), "wrench"_a.none(), "version"_a,
      "Encode a command datagram; None for content that cannot go on the wire.");

  m.def(
      "arm_gravity",
      [](std::vector<double> rows, double gravity, std::vector<double> q) {
        if (q.size() != std::size_t(kJoints)) throw std::invalid_argument("q: seven values");
        rigid::Link links[kJoints];
        links_from(rows, links);
        double g[kJoints];
        rigid::gravity_torques(links, gravity, q.data(), g);
        return list7(g);
      },
      "rows"_a, "gravity"_a, "q"_a,
      "g(q) of seven links (7 x 28 rows), N m: the arm loop's gravity view (tests).");
  m.def(
      "arm_mass_diagonal",
      [](std::vector<double> rows, std::vector<double> q, std::vector<int> which) {
        if (q.size() != std::size_t(kJoints) || which.size() != std::size_t(kJoints))
          throw std::invalid_argument("q, which: seven values each");
        rigid::Link links[kJoints];
        links_from(rows, links);
        bool w[kJoints];
        for (int i = 0; i < kJoints; ++i) w[i] = which[i] != 0;
        double out[kJoints];
        mass_diagonal(links, q.data(), w, out);
        return list7(out);
      },
      "rows"_a, "q"_a, "which"_a,
      "M_ii(q) of the joints in `which` (others 0) from seven links (7 x 28 rows), kg m^2: "
      "the arm loop's gain-scheduling inertia (tests).");
  m.def("crc32", [](nb::bytes data) {
    return crc32(reinterpret_cast<const uint8_t*>(data.c_str()), data.size());
  });

  nb::class_<ControllerConfig>(m, "ControllerConfig")
      .def(nb::init<>())
      .def_rw("law", &ControllerConfig::law)
      .def_rw("Jc", &ControllerConfig::Jc)
      .def_rw("bc", &ControllerConfig::bc)
      .def_rw("Jl", &ControllerConfig::Jl)
      .def_rw("bl", &ControllerConfig::bl)
      .def_rw("K", &ControllerConfig::K)
      .def_rw("Cp", &ControllerConfig::Cp)
      .def_rw("Cd", &ControllerConfig::Cd)
      .def_rw("Ct", &ControllerConfig::Ct)
      .def_rw("Cu", &ControllerConfig::Cu)
      .def_rw("alpha_v", &ControllerConfig::alpha_v)
      .def_rw("alpha_t", &ControllerConfig::alpha_t)
      .def_rw("inv_dt", &ControllerConfig::inv_dt)
      .def_rw("inv_K", &ControllerConfig::inv_K)
      .def_rw("slew", &ControllerConfig::slew)
      .def_rw("lim_position", &ControllerConfig::lim_position)
      .def_rw("lim_velocity", &ControllerConfig::lim_velocity)
      .def_rw("lim_acceleration", &ControllerConfig::lim_acceleration)
      .def_rw("lim_jerk", &ControllerConfig::lim_jerk)
      .def_rw("lim_snap", &ControllerConfig::lim_snap)
      .def_rw("lim_torque", &ControllerConfig::lim_torque)
      .def_rw("lim_torque_rate", &ControllerConfig::lim_torque_rate)
      .def_rw("ff_gain", &ControllerConfig::ff_gain)
      .def_rw("ff_mode", &ControllerConfig::ff_mode)
      .def(
          "set_following",
          [](ControllerConfig& c, const std::vector<double>& ad, const std::vector<double>& bu,
             const std::vector<double>& bw, const std::vector<double>& k) {
            if (ad.size() != 16 || bu.size() != 4 || bw.size() != 4 || k.size() != 4)
              throw std::invalid_argument("model-following: Ad 16, Bu 4, Bw 4, Kx 4 values");
            for (int i = 0; i < 16; ++i) c.mf_Ad[i] = ad[i];
            for (int i = 0; i < 4; ++i) {
              c.mf_Bu[i] = bu[i];
              c.mf_Bw[i] = bw[i];
              c.mf_K[i] = k[i];
            }
          },
          "Set the model-following internal joint (row-major Ad, Bu, Bw) and its gains Kx.")
      .def_rw("fc", &ControllerConfig::fc)
      .def_rw("fd", &ControllerConfig::fd)
      .def_rw("inv_vs2", &ControllerConfig::inv_vs2)
      .def_rw("inv_eps", &ControllerConfig::inv_eps)
      .def_rw("bv", &ControllerConfig::bv)
      .def_rw("beta", &ControllerConfig::beta)
      .def_rw("lead", &ControllerConfig::lead)
      .def_rw("k_bc", &ControllerConfig::k_bc)
      .def_rw("delay", &ControllerConfig::delay)
      .def_rw("ripple_mode", &ControllerConfig::ripple_mode)
      .def_rw("ripple_horizon", &ControllerConfig::ripple_horizon)
      .def_rw("ripple_lag", &ControllerConfig::ripple_lag)
      .def_rw("notch_mu", &ControllerConfig::notch_mu)
      .def_rw("notch_alpha", &ControllerConfig::notch_alpha)
      .def_rw("notch_min_rate", &ControllerConfig::notch_min_rate)
      .def_rw("gov_inv_cp", &ControllerConfig::gov_inv_cp)
      .def_rw("gov_w2dt", &ControllerConfig::gov_w2dt)
      .def_rw("gov_2wdt", &ControllerConfig::gov_2wdt)
      .def_rw("gov_dt", &ControllerConfig::gov_dt)
      .def_rw("gov_lin", &ControllerConfig::gov_lin)
      .def_rw("gov_w2dt_hi", &ControllerConfig::gov_w2dt_hi)
      .def_rw("gov_2wdt_hi", &ControllerConfig::gov_2wdt_hi)
      .def_prop_ro("ripple_n", [](const ControllerConfig& c) { return c.ripple_n; })
      .def(
          "set_ripple",
          [](ControllerConfig& c, const std::vector<double>& k, const std::vector<double>& a,
             const std::vector<double>& p) {
            if (k.size() != a.size() || k.size() != p.size() || k.empty() ||
                k.size() > size_t(kMaxRippleHarmonics))
              throw std::invalid_argument("ripple: 1..8 harmonics, same length k, a, p");
            c.ripple_n = int(k.size());
            for (size_t i = 0; i < k.size(); ++i) {
              c.ripple_k[i] = k[i];
              c.ripple_a[i] = a[i];
              c.ripple_p[i] = p[i];
            }
          },
          "Set the ripple harmonics: wavenumbers (rad/rad), amplitudes (N m), phases (rad).");

  struct Controller {
    ControllerConfig c;
    ControllerState s;
  };
  nb::class_<Controller>(m, "Controller")
      .def("__init__",
           [](Controller* self, const ControllerConfig& c) {
             if (c.delay < 0 || c.delay > kMaxDelay)
               throw std::invalid_argument("measurement delay must be 0..100 samples");
             if (c.ripple_mode < 0 || c.ripple_mode > 2 || (c.ripple_mode && c.ripple_n < 1))
               throw std::invalid_argument("ripple compensation needs 1..8 harmonics");
             if (c.ff_mode < kFFNone || c.ff_mode > kFFFollowing)
               throw std::invalid_argument("feedforward mode must be 0..3");
             new (self) Controller{c, ControllerState()};
             self->s.reset();
             self->s.gains = design_gains(c);
           })
      .def("step",
           [](Controller& k, double t, double theta_m, double tau_J, double pos, double vel,
              double acc, double jerk, double snap) {
             Reference r{pos, vel, acc, jerk, snap};
             return step(k.c, k.s, t, theta_m, tau_J, r);
           })
      .def("reset", [](Controller& k) { k.s.reset(); })
      .def("sent", [](Controller& k, double tau) { sent(k.c, k.s, tau); })
      .def_prop_ro("saturated", [](Controller& k) { return k.s.saturated; })
      .def_prop_ro("gov_pos", [](Controller& k) { return k.s.gov_pos; })
      .def_prop_ro("fault", [](Controller& k) { return k.s.fault; })
      .def_prop_ro("theta_l_est", [](Controller& k) { return k.s.theta_l_est; })
      .def_prop_ro("tau_d", [](Controller& k) { return k.s.tau_d; })
      .def_prop_ro("ripple_ff", [](Controller& k) { return k.s.ripple_ff; })
      .def_prop_ro("tau_ff", [](Controller& k) { return k.s.tau_ff; })
      .def_prop_ro("ff_u", [](Controller& k) { return k.s.ff_u; })
      .def_prop_ro("ff_limited", [](Controller& k) { return k.s.ff_limited; })
      .def_prop_ro("ff_x", [](Controller& k) {
        return std::vector<double>(k.s.ff_x, k.s.ff_x + 4);
      });

  nb::class_<SessionConfig>(m, "SessionConfig")
      .def(nb::init<>())
      .def_rw("robot_ip", &SessionConfig::robot_ip)
      .def_rw("robot_port", &SessionConfig::robot_port)
      .def_rw("bind_host", &SessionConfig::bind_host)
      .def_rw("port", &SessionConfig::port)
      .def_rw("connect_robot", &SessionConfig::connect_robot)
      .def_prop_rw(
          "version", [](SessionConfig& c) { return int(c.version); },
          [](SessionConfig& c, int v) { c.version = version_of(v); })
      .def_rw("command_mode", &SessionConfig::command_mode)
      .def_rw("torque_sign", &SessionConfig::torque_sign)
      .def_rw("max_missed", &SessionConfig::max_missed)
      .def_rw("gap_timeout_s", &SessionConfig::gap_timeout_s)
      .def_rw("default_send_period_s", &SessionConfig::default_send_period_s)
      .def_rw("dither_rad", &SessionConfig::dither_rad)
      .def_rw("dither_hz", &SessionConfig::dither_hz)
      .def_rw("max_jump", &SessionConfig::max_jump)
      .def_rw("confirm", &SessionConfig::confirm)
      .def_rw("max_abs_position", &SessionConfig::max_abs_position)
      .def_rw("max_abs_torque", &SessionConfig::max_abs_torque)
      .def_rw("max_implausible_run", &SessionConfig::max_implausible_run)
      .def_rw("max_unconfirmed_run", &SessionConfig::max_unconfirmed_run)
      .def("set_guard_limit",
           [](SessionConfig& c, const std::string& name, std::vector<double> v) {
             if (v.size() != kJoints) throw std::invalid_argument("guard limits need seven values");
             double* dst = nullptr;
             if (name == "max_anchor_mismatch") dst = c.guard.max_anchor_mismatch;
             else if (name == "max_measured_velocity") dst = c.guard.max_measured_velocity;
             else if (name == "max_measured_acceleration") dst = c.guard.max_measured_acceleration;
             else if (name == "max_measured_torque") dst = c.guard.max_measured_torque;
             else if (name == "max_measured_torque_rate") dst = c.guard.max_measured_torque_rate;
             else if (name == "measured_position_noise") dst = c.guard.measured_position_noise;
             else if (name == "measured_torque_noise") dst = c.guard.measured_torque_noise;
             else throw std::invalid_argument("unknown guard limit '" + name + "'");
             for (int i = 0; i < kJoints; ++i) dst[i] = v[i];
           })
      .def_rw("fifo_priority", &SessionConfig::fifo_priority)
      .def_rw("cpus", &SessionConfig::cpus)
      .def_rw("mlock", &SessionConfig::mlock)
      .def_rw("busy_poll", &SessionConfig::busy_poll)
      .def_rw("pace", &SessionConfig::pace)
      .def_rw("run_s", &SessionConfig::run_s)
      .def_rw("end_on_idle", &SessionConfig::end_on_idle)
      .def_rw("end_on_dropout", &SessionConfig::end_on_dropout)
      .def_rw("robot_clock", &SessionConfig::robot_clock)
      .def_rw("clock_offset", &SessionConfig::clock_offset)
      .def("set_guard", [](SessionConfig& c, std::vector<double> tmax, std::vector<double> rate,
                           std::vector<double> offset, std::vector<double> vmax) {
        if (tmax.size() != kJoints || rate.size() != kJoints || offset.size() != kJoints ||
            vmax.size() != kJoints)
          throw std::invalid_argument("guard limits need seven values each");
        for (int i = 0; i < kJoints; ++i) {
          c.guard.max_torque[i] = tmax[i];
          c.guard.max_torque_rate[i] = rate[i];
          c.guard.max_position_offset[i] = offset[i];
          c.guard.max_joint_velocity[i] = vmax[i];
        }
      });

  nb::class_<Session>(m, "Session")
      .def(nb::init<const SessionConfig&, std::size_t, int>(), "config"_a, "log_capacity_pow2"_a,
           "mode"_a, "A session of one command mode (lbrtrack.core.vocabulary.CycleMode).")
      .def_prop_ro("mode", &Session::mode)
      .def("set_controller",
           [](Session& s, int i, const ControllerConfig& c) {
             if (i < 0 || i >= kJoints) throw std::invalid_argument("joint index 0..6");
             if (c.delay < 0 || c.delay > kMaxDelay)
               throw std::invalid_argument("measurement delay must be 0..100 samples");
             if (c.ripple_mode < 0 || c.ripple_mode > 2 || (c.ripple_mode && c.ripple_n < 1))
               throw std::invalid_argument("ripple compensation needs 1..8 harmonics");
             s.cyc.ctrl[i] = c;
             s.cyc.st[i].gains = design_gains(c);  // the run starts on the design's gains
             s.cyc.inv_K[i] = c.inv_K;
           })
      .def("controller_config",
           [](Session& s, int i) {
             if (i < 0 || i >= kJoints) throw std::invalid_argument("joint index 0..6");
             return s.cyc.ctrl[i];
           }, "joint"_a,
           "A copy of joint i's configuration as the loop holds it (frozen once set: a gain "
           "schedule moves the gains in force, never the config).")
      .def("set_inv_K",
           [](Session& s, std::vector<double> inv_K) {
             if (inv_K.size() != kJoints) throw std::invalid_argument("seven values");
             for (int i = 0; i < kJoints; ++i) s.cyc.inv_K[i] = inv_K[i];
           })
      .def(
          "set_watchdog",
          [](Session& s, double saturation_time, double error_bound, bool trip_on_fault,
             bool enabled) {
            s.cyc.wd_cfg = WatchdogConfig{saturation_time, error_bound, trip_on_fault, enabled};
          },
          "The saturation watchdog (lbrtrack.control.runtime.watchdog.WatchdogConfig).")
      .def("watchdog",
           [](Session& s) {
             const WatchdogState& w = s.cyc.wd;
             nb::dict d;
             d["saturated_cycles"] = w.saturated_cycles;
             d["longest_run"] = w.longest_run;
             d["longest_joint"] = w.longest_joint;
             d["trips"] = w.trips;
             d["reason"] = w.reason;
             d["t_trip"] = w.t_trip;
             d["value"] = w.value;
             return d;
           })
      .def("set_blend",
           [](Session& s, double min_time, double vmax, double amax, double start_amax) {
             s.cyc.blend.min_time = min_time;
             s.cyc.blend.max_velocity = vmax;
             s.cyc.blend.max_acceleration = amax;
             s.cyc.blend.start_acceleration = start_amax;
           }, "min_time"_a, "max_velocity"_a, "max_acceleration"_a,
           "start_acceleration"_a = 0.5)
      .def("set_table", &set_table, "table"_a, "dt"_a, "duration"_a)
      .def("set_excitation",
           [](Session& s, std::vector<double> table, int joint, double dt, double max_position,
              double max_velocity, double max_torque, double kp, double kd, double alpha,
              int n_ramp, double bias_v, double bias_a, double kv) {
             if (joint < 0 || joint >= kJoints) throw std::invalid_argument("joint 0..6");
             Excitation& e = mode_cycle<ExcitationCycle>(s, "set_excitation").exc;
             e.table = std::move(table);
             e.joint = joint;
             e.dt = dt;
             e.max_position = max_position;
             e.max_velocity = max_velocity;
             e.max_torque = max_torque;
             e.kp = kp;
             e.kd = kd;
             e.alpha = alpha;
             e.n_ramp = n_ramp < 1 ? 1 : n_ramp;
             e.bias_v = bias_v;
             e.bias_a = bias_a;
             e.kv = kv;
           })
      .def("excitation_state",
           [](Session& s) {
             const Excitation& e = mode_cycle<ExcitationCycle>(s, "excitation_state").exc;
             nb::dict d;
             d["done"] = e.done;
             d["reason"] = e.reason;
             d["reason_value"] = e.reason_value;
             d["reason_t"] = e.reason_t;
             d["runs"] = e.runs;
             d["k"] = e.k;
             return d;
           })
      .def("set_live",
           [](Session& s, double max_age) {
             s.cyc.desired.live = true;
             s.cyc.desired.max_age = max_age;
           })
      .def("set_arm",
           [](Session& s, double max_age) {
             if (!s.arm)
               throw std::invalid_argument(std::string("set_arm: the session's mode is ") +
                                           kCycleModeCodes[s.mode()].name +
                                           ", not ARM_TORQUE or ARM_POSITION");
             for (int i = 0; i < kJoints; ++i) {
               Desired& d = s.arm->joint_desired(i);
               d.live = true;
               d.max_age = max_age;
             }
             for (auto& b : s.arm->arm_blend) b = s.cyc.blend;
           }, "max_age"_a,
           "Whole arm: every joint follows its own live target (after set_blend).")
      .def("set_gravity",
           [](Session& s, std::vector<double> rows, double gravity) {
             ArmTorque& a = mode_cycle<ArmTorque>(s, "set_gravity");
             links_from(rows, a.grav_links);
             a.gravity = gravity;
             a.gravity_view = true;
           }, "rows"_a, "gravity"_a,
           "The arm's gravity view from the load data's links (7 x 28 rows), m/s^2.")
      .def("set_schedule_links",
           [](Session& s, std::vector<double> rows, double lead) {
             ArmTorque& a = mode_cycle<ArmTorque>(s, "set_schedule_links");
             if (!a.schedule) a.schedule = std::make_unique<ArmSchedule>();
             links_from(rows, a.schedule->links);
             a.schedule->lead = lead;
           }, "rows"_a, "lead"_a,
           "Gain scheduling on M(q): the load data's links (7 x 28 rows) and the lead (s) of "
           "the pose it is evaluated at; then set_joint_schedule per scheduled joint.")
      .def("set_joint_schedule",
           [](Session& s, int i, bool gains, bool ff_inertial, std::vector<double> grid,
              std::vector<double> log_grid, std::vector<double> coef) {
             ArmTorque& a = mode_cycle<ArmTorque>(s, "set_joint_schedule");
             if (!a.schedule) throw std::invalid_argument("set_schedule_links first");
             if (i < 0 || i >= kJoints) throw std::invalid_argument("joint index 0..6");
             std::size_t n = grid.size();
             if (n < 2 || n > std::size_t(kMaxScheduleGrid) || log_grid.size() != n ||
                 coef.size() != (n - 1) * 4 * kScheduleGains)
               throw std::invalid_argument(
                   "schedule: 2..257 grid points, as many logs, 16 coefficients per interval");
             JointSchedule& j = a.schedule->joint[i];
             j.on = true;
             j.gains = gains;
             j.ff_inertial = ff_inertial;
             j.n = int(n);
             for (std::size_t k = 0; k < n; ++k) {
               j.grid[k] = grid[k];
               j.log_grid[k] = log_grid[k];
             }
             for (std::size_t k = 0; k + 1 < n; ++k)
               for (int c = 0; c < 4 * kScheduleGains; ++c)
                 j.coef[k][c] = coef[k * 4 * kScheduleGains + c];
           }, "joint"_a, "gains"_a, "ff_inertial"_a, "grid"_a, "log_grid"_a, "coef"_a,
           "One joint's frozen schedule (lbrtrack.control.runtime.schedule.JointGainTable).")
      .def("schedule_state",
           [](Session& s) {
             nb::dict d;
             ArmTorque* arm = std::get_if<ArmTorque>(&s.cycle_state);
             if (!arm || !arm->schedule) return d;
             const ScheduleState& a = arm->schedule_run;
             d["jl"] = list7(a.jl);
             d["updates"] = a.updates;
             d["held"] = a.held;
             nb::list gains;
             for (int i = 0; i < kJoints; ++i) {
               const Gains& c = s.cyc.st[i].gains;
               nb::list g;
               g.append(c.Cp);
               g.append(c.Cd);
               g.append(c.Ct);
               g.append(c.Cu);
               gains.append(g);
             }
             d["gains"] = gains;
             return d;
           }, "The Jl in use per joint (kg m^2; 0: not scheduled), the gains in force, the "
              "counts of set and held cycles (read after the run, or between stepped cycles).")
      .def("publish_arm_target",
           [](Session& s, int i, double t0, double th, double om, double al, double je,
              int status) {
             if (i < 0 || i >= kJoints) throw std::invalid_argument("joint index 0..6");
             (i ? s.arm_targets[i] : s.target).publish(t0, th, om, al, je, status);
           })
      .def("arm_state",
           [](Session& s) {
             nb::dict d;
             nb::list est, des;
             for (int i = 0; i < kJoints; ++i) {
               est.append(s.a_arm_est[i].load(std::memory_order_relaxed));
               des.append(s.a_arm_des[i].load(std::memory_order_relaxed));
             }
             d["est"] = est;
             d["des"] = des;
             return d;
           })
      .def("publish_target",
           [](Session& s, double t0, double th, double om, double al, double je, int status) {
             s.target.publish(t0, th, om, al, je, status);
           })
      .def("open", &Session::open)
      .def("close", &Session::close)
      .def_prop_ro("local_port", &Session::local_port)
      .def("start", &Session::start)
      .def("stop", &Session::stop)
      .def("join", &Session::join, nb::call_guard<nb::gil_scoped_release>())
      .def("step",
           [](Session& s, double timeout_s) {
             if (s.running()) throw std::runtime_error("step: the loop thread is running");
             int ms = timeout_s <= 0.0 ? 0 : int(std::ceil(timeout_s * 1e3));
             nb::gil_scoped_release release;
             return s.step(ms);
           }, "timeout_s"_a,
           "One cycle from the socket on this thread (no loop thread): -1 none, 0 a cycle, "
           ">0 the end reason.")
      .def_prop_ro("running", &Session::running)
      .def_prop_ro("end_reason", &Session::end_reason)
      .def("process",
           [](Session& s, nb::bytes data, int64_t t_recv_ns) -> nb::object {
             uint8_t reply[kMaxDatagram + 64];
             std::size_t n = data.size() > kMaxDatagram + 1 ? kMaxDatagram + 1 : data.size();
             std::size_t k =
                 s.process(reinterpret_cast<const uint8_t*>(data.c_str()), n, t_recv_ns, reply);
             if (k == 0) return nb::none();
             return nb::bytes(reinterpret_cast<const char*>(reply), k);
           })
      .def("measurement",
           [](Session& s) {  // read after the loop, or between process() calls
             nb::dict d;
             d["held"] = s.check.held;
             d["implausible_run"] = s.check.implausible_run;
             d["worst_joint"] = s.check.worst_joint;
             d["ended"] = s.ended_implausible();
             d["unconfirmed_run"] = s.unconfirmed_run();
             d["kind"] = s.end_kind();
             return d;
           })
      .def("snapshot",
           [](Session& s) {
             nb::dict d;
             d["t"] = s.a_t.load();
             d["t_active"] = s.a_t_active.load();
             d["theta_l_est"] = s.a_est.load();
             d["theta_l_des"] = s.a_des.load();
             d["tau_d"] = s.a_tau.load();
             d["state"] = s.a_state.load();
             d["quality"] = s.a_quality.load();
             d["fault"] = s.a_fault.load();
             d["target"] = s.a_target.load();
             d["anchors"] = s.a_anchors.load();
             d["active_cycles"] = s.a_active_cycles.load();
             d["saturated_cycles"] = s.a_saturated.load();
             d["watchdog_trips"] = s.a_wd_trips.load();
             d["watchdog_reason"] = s.a_wd_reason.load();
             d["accepted"] = s.a_accepted.load();
             d["last_rx_ns"] = s.a_last_rx_ns.load();
             d["sent"] = s.a_sent.load();
             d["late"] = s.a_late.load();
             d["missed"] = s.a_missed.load();
             d["latency_count"] = s.a_latency_count.load();
             d["latency_total_ns"] = s.a_latency_total_ns.load();
             d["latency_max_ns"] = s.a_latency_max_ns.load();
             return d;
           })
      .def("stats",
           [](Session& s) {
             if (s.running()) throw std::runtime_error("statistics are read after the loop");
             const Stats& st = s.stats;
             nb::dict d;
             d["received"] = st.received;
             d["accepted"] = st.accepted;
             d["sent"] = st.sent;
             d["late"] = st.late;
             d["missed"] = st.missed;
             d["skipped_stale"] = st.skipped_stale;
             d["resyncs"] = st.resyncs;
             d["foreign"] = st.foreign;
             d["hook_errors"] = st.hook_errors;
             d["encode_errors"] = st.encode_errors;
             d["send_errors"] = st.send_errors;
             d["mode_mismatch"] = st.mode_mismatch;
             d["implausible"] = st.implausible;
             d["measurement_held"] = st.measurement_held;
             nb::dict rej;
             for (int r = 1; r < kRejectCount; ++r) rej[reject_name(r)] = st.rejected[r];
             d["rejected"] = rej;
             nb::list q, ss;
             for (auto c : st.quality) q.append(c);
             for (auto c : st.state) ss.append(c);
             d["quality"] = q;
             d["state"] = ss;
             d["period"] = histogram_dict(st.period);
             d["latency"] = histogram_dict(st.latency);
             const GuardCounts& g = s.guard.n;
             nb::dict gd;
             gd["non_finite"] = g.non_finite;
             gd["torque_clamped"] = g.torque_clamped;
             gd["rate_limited"] = g.rate_limited;
             gd["offset_clamped"] = g.offset_clamped;
             gd["step_limited"] = g.step_limited;
             d["guard"] = gd;
             return d;
           })
      .def("realtime_report",
           [](Session& s) {
             nb::dict d;
             d["fifo"] = s.rt.fifo;
             d["affinity"] = s.rt.affinity;
             d["mlocked"] = s.rt.mlocked;
             d["busy_poll"] = s.rt.busy_poll;
             d["notes"] = s.rt.notes;
             return d;
           })
      .def("controller_faults",
           [](Session& s) {
             nb::list l;
             for (auto& c : s.cyc.st) l.append(c.fault);
             return l;
           })
      .def_prop_ro("log_pending", [](Session& s) { return s.log.pending(); })
      .def_prop_ro("log_dropped", [](Session& s) { return s.log.dropped(); })
      .def("drain_log", [](Session& s) {
        std::size_t n = s.log.pending();
        double* buf = new double[(n ? n : 1) * kLogColumns];
        std::size_t got = s.log.pop(buf, n);
        nb::capsule owner(buf, [](void* p) noexcept { delete[] static_cast<double*>(p); });
        return nb::ndarray<nb::numpy, double, nb::ndim<2>>(buf, {got, std::size_t(kLogColumns)},
                                                          owner);
      });
}
