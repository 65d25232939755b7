#pragma once
// deltactd's main, with the bus as a parameter: main.cpp passes SocketCAN, the tests'
// harness (tests/daemon) an in-process loopback bus with simulated drives, so that the
// daemon's whole life (signals, status socket, exit statuses, start policy, the drives
// left quiet) is tested natively as the real program.
#include <functional>
#include <memory>
#include <string>

#include "delta/io/transport.hpp"
#include "delta/node/config.hpp"

namespace delta::daemon {

/// Opens the bus of `cfg` (cfg.interface, cfg.master.fd); nullptr with `error` if it cannot.
using BusOpener = std::function<std::unique_ptr<io::Transport>(const node::NodeConfig& cfg, std::string& error)>;

/// The daemon: command line, configuration, lock, real time, bus, node, status socket,
/// telemetry, systemd notification, signals, the stop and the exit status (lifecycle.hpp).
int run_daemon(int argc, char** argv, const BusOpener& open_bus);

}  // namespace delta::daemon
