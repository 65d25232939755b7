// deltactd: the controller node daemon on a SocketCAN bus. Its life is daemon.cpp
// (run_daemon); see include/delta/node/node.hpp for the cycle and lifecycle.hpp for
// the exit statuses.
#include "daemon.hpp"
#include "delta/io/socketcan.hpp"

int main(int argc, char** argv) {
  return delta::daemon::run_daemon(
      argc, argv, [](const delta::node::NodeConfig& cfg, std::string& error) -> std::unique_ptr<delta::io::Transport> {
        delta::io::SocketCanOptions opt;
        opt.interface = cfg.interface;
        opt.fd = cfg.master.fd;
        return delta::io::SocketCanTransport::open(opt, error);
      });
}
