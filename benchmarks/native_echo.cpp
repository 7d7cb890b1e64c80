// The floor of a compiled FRI client: receive a monitoring datagram, decode and validate it with
// the project's native codec, answer with a hold command (measured position, zero torque), and
// record the client-side processing time (datagram received -> reply sent).
//
//   native_echo ROBOT_IP ROBOT_PORT LOCAL_PORT VERSION_INDEX SECONDS
//
// Prints one JSON object: cycles, p50_us, p99_us, max_us.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "lbrtrack/codec.hpp"

using namespace lbrtrack;

static long long now_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

int main(int argc, char** argv) {
  if (argc != 6) {
    std::fprintf(stderr, "usage: native_echo ROBOT_IP ROBOT_PORT LOCAL_PORT VERSION SECONDS\n");
    return 2;
  }
  Version v = Version(std::atoi(argv[4]));
  double seconds = std::atof(argv[5]);
  int fd = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in local{};
  local.sin_family = AF_INET;
  local.sin_port = htons(uint16_t(std::atoi(argv[3])));
  inet_pton(AF_INET, "127.0.0.1", &local.sin_addr);
  if (bind(fd, reinterpret_cast<sockaddr*>(&local), sizeof local) != 0) return 3;
  sockaddr_in robot{};
  robot.sin_family = AF_INET;
  robot.sin_port = htons(uint16_t(std::atoi(argv[2])));
  inet_pton(AF_INET, argv[1], &robot.sin_addr);
  if (connect(fd, reinterpret_cast<sockaddr*>(&robot), sizeof robot) != 0) return 4;
  std::vector<long long> lat;
  lat.reserve(size_t(seconds * 1100) + 16);
  Monitoring m;
  uint8_t rx[2048], tx[2048];
  double q[kJoints], tau[kJoints] = {};
  uint32_t seq = 0;
  long long end = now_ns() + (long long)(seconds * 1e9);
  pollfd pfd{fd, POLLIN, 0};
  while (now_ns() < end) {
    if (poll(&pfd, 1, 10) <= 0) continue;
    ssize_t n = recv(fd, rx, sizeof rx, MSG_DONTWAIT);
    if (n <= 0) continue;
    long long t0 = now_ns();
    if (decode_monitoring(rx, size_t(n), v, m) != kOk) continue;
    if (m.session_state == 0) continue;
    CommandOut c;
    c.sequence_counter = seq;
    c.reflected_sequence_counter = m.sequence_counter;
    if (m.session_state == 3 || m.session_state == 4) {
      for (int i = 0; i < kJoints; ++i) q[i] = m.mjp.v[i];
      c.joint_position = q;
      c.joint_torque = tau;
    } else if (is_1x(v) && m.has_cjp) {
      c.joint_position = m.cjp.v;
    }
    size_t k = encode_command(c, v, tx);
    if (k && send(fd, tx, k, 0) > 0) {
      lat.push_back(now_ns() - t0);
      ++seq;
    }
  }
  std::sort(lat.begin(), lat.end());
  auto pct = [&](double p) {
    return lat.empty() ? 0.0 : lat[std::min(lat.size() - 1, size_t(p * lat.size()))] * 1e-3;
  };
  std::printf("{\"cycles\": %zu, \"p50_us\": %.2f, \"p99_us\": %.2f, \"max_us\": %.2f}\n",
              lat.size(), pct(0.5), pct(0.99), lat.empty() ? 0.0 : lat.back() * 1e-3);
  return 0;
}
