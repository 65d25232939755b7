// deltactl: sends one request to deltactd's status socket and prints the reply.
//   deltactl [--socket PATH] [--timeout S] status [--json] | start | stop | reset | payload KG
// Exit status (README "Operating the daemon"):
//   0  the daemon answered "ok ..." (or with the status)
//   1  it answered "error: ..." (request not understood, not permitted, or not taken by
//      the control loop in time: then withdrawn, nothing done)
//   2  it cannot be reached, or no complete reply came within --timeout
//   3  it answered "refused: ..." (the command cannot be honoured in this state; nothing changed)
#include <CLI/CLI.hpp>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>

namespace {

using Clock = std::chrono::steady_clock;

int remaining_ms(Clock::time_point end) {
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()).count();
  return ms > 0 ? static_cast<int>(ms) : 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"deltactl: status and commands of a running deltactd"};
  std::string path = "/run/delta-ct/delta/status.sock";
  std::string command;
  std::string arg;
  bool json = false;
  double timeout_s = 5.0;
  app.add_option("--socket", path, "deltactd's status socket (status.socket in its YAML)");
  app.add_option("--timeout", timeout_s, "seconds for the connection and the whole reply (default 5)")
      ->check(CLI::PositiveNumber);
  app.add_option("command", command, "status | start | stop | reset | payload")
      ->required()
      ->check(CLI::IsMember({"status", "start", "stop", "reset", "payload"}));
  app.add_option("value", arg, "payload in kg (payload only)");
  app.add_flag("--json", json, "status as one JSON object");
  app.footer("Exit status: 0 ok, 1 error (not understood, not permitted, not taken), 2 daemon not reached or "
             "no reply in time, 3 refused in the daemon's state.");
  CLI11_PARSE(app, argc, argv);
  if (command == "payload" && arg.empty()) {
    std::fprintf(stderr, "deltactl: payload needs a value in kg\n");
    return 1;
  }
  std::string line = command;
  if (command == "payload") line += " " + arg;
  if (command == "status" && json) line += " json";
  line += "\n";

  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  if (path.size() >= sizeof a.sun_path) {
    std::fprintf(stderr, "deltactl: %s: path too long\n", path.c_str());
    return 2;
  }
  std::memcpy(a.sun_path, path.c_str(), path.size() + 1);
  const Clock::time_point end = Clock::now() + std::chrono::milliseconds(static_cast<long>(timeout_s * 1000.0));
  // Connect without blocking: a daemon whose queue of connections is full answers EAGAIN;
  // try again until the time-out.
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) {
    std::fprintf(stderr, "deltactl: socket: %s\n", std::strerror(errno));
    return 2;
  }
  for (;;) {
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) break;
    if (errno != EAGAIN || remaining_ms(end) == 0) {
      std::fprintf(stderr, "deltactl: %s: %s\n", path.c_str(),
                   errno == EAGAIN ? "the daemon accepts no connection (busy): timed out" : std::strerror(errno));
      ::close(fd);
      return 2;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::size_t off = 0;
  while (off < line.size()) {
    const ssize_t n = ::send(fd, line.data() + off, line.size() - off, MSG_NOSIGNAL);
    if (n > 0) {
      off += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) {
      pollfd p{fd, POLLOUT, 0};
      if (::poll(&p, 1, remaining_ms(end)) > 0) continue;
    }
    // The daemon may have answered and closed before taking the request (busy): read it.
    if (n < 0 && (errno == EPIPE || errno == ECONNRESET)) break;
    std::fprintf(stderr, "deltactl: %s: %s\n", path.c_str(), n < 0 && errno != EAGAIN ? std::strerror(errno) : "send timed out");
    ::close(fd);
    return 2;
  }
  std::string reply;
  char buf[4096];
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    const int left = remaining_ms(end);
    if (left == 0 || ::poll(&p, 1, left) <= 0) {
      std::fprintf(stderr, "deltactl: %s: no complete reply within %g s%s\n", path.c_str(), timeout_s,
                   command == "status" || command == "payload"
                       ? ""
                       : " (the daemon may still act on the command: deltactl status shows its state)");
      ::close(fd);
      return 2;
    }
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) continue;
    if (n <= 0) break;
    reply.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  std::fputs(reply.c_str(), stdout);
  if (reply.empty()) {
    std::fprintf(stderr, "deltactl: %s: the daemon closed the connection without a reply\n", path.c_str());
    return 2;
  }
  if (reply.rfind("error:", 0) == 0) return 1;
  if (reply.rfind("refused:", 0) == 0) return 3;
  return 0;
}
