// deltactl: sends one request to deltactd's status socket and prints the reply.
//   deltactl --socket PATH status [--json] | start | stop | reset | payload KG
// Exit status: 0 on success, 1 if the daemon answered "error: ...", 2 if it cannot be reached.
#include <CLI/CLI.hpp>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

int main(int argc, char** argv) {
  CLI::App app{"deltactl: status and commands of a running deltactd"};
  std::string path = "/run/delta-ct/delta/status.sock";
  std::string command;
  std::string arg;
  bool json = false;
  app.add_option("--socket", path, "deltactd's status socket (status.socket in its YAML)");
  app.add_option("command", command, "status | start | stop | reset | payload")
      ->required()
      ->check(CLI::IsMember({"status", "start", "stop", "reset", "payload"}));
  app.add_option("value", arg, "payload in kg (payload only)");
  app.add_flag("--json", json, "status as one JSON object");
  CLI11_PARSE(app, argc, argv);
  if (command == "payload" && arg.empty()) {
    std::fprintf(stderr, "deltactl: payload needs a value in kg\n");
    return 2;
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
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0 || ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    std::fprintf(stderr, "deltactl: %s: %s\n", path.c_str(), std::strerror(errno));
    return 2;
  }
  if (::write(fd, line.data(), line.size()) != static_cast<ssize_t>(line.size())) {
    std::fprintf(stderr, "deltactl: %s: %s\n", path.c_str(), std::strerror(errno));
    return 2;
  }
  std::string reply;
  char buf[4096];
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 3000) <= 0) {
      std::fprintf(stderr, "deltactl: %s: no reply\n", path.c_str());
      return 2;
    }
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n <= 0) break;
    reply.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  std::fputs(reply.c_str(), stdout);
  return reply.rfind("error:", 0) == 0 ? 1 : 0;
}
