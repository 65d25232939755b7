#pragma once
// The daemon's status socket: a unix stream socket, one request line per connection,
// one reply, then the server closes. Requests:
//   status | status json     state, drives (NMT, CiA 402, last EMCY, errors), cycle
//                            statistics, bus load (text or one JSON object)
//   start | stop | reset     operator commands (they move the robot)
//   payload KG               the model's payload belief [kg]
// Queries are answered for anyone who can connect (the socket is mode 0660, group of
// the daemon); commands only for a peer (SO_PEERCRED) with the daemon's user id or
// group id, or root. Replies start with "ok" or "error: reason" for commands.
// Not real-time: a thread of its own, SCHED_OTHER.
#include <atomic>
#include <string>
#include <thread>

#include "delta/node/node.hpp"
#include "delta/rt/stats.hpp"

namespace delta::node {

/// Text and JSON forms of the status (allocating; for the socket and tests).
std::string format_status_text(const NodeConfig& cfg, const NodeStatus& s, const rt::StatsSnapshot* stats);
std::string format_status_json(const NodeConfig& cfg, const NodeStatus& s, const rt::StatsSnapshot* stats);

/// Peer credentials of a request.
struct Peer {
  unsigned uid = 0;
  unsigned gid = 0;
};

/// Handles one request line (no I/O): the reply text. `owner` = the daemon's ids.
std::string handle_status_request(const std::string& line, const Peer& peer, const Peer& owner, Node& node,
                                  const rt::CycleStats* stats);

class StatusServer {
 public:
  StatusServer(std::string path, Node& node, const rt::CycleStats* stats);
  ~StatusServer();
  StatusServer(const StatusServer&) = delete;
  StatusServer& operator=(const StatusServer&) = delete;
  /// Creates the socket (removing a stale one) and starts the thread; false + error.
  bool start(std::string& error);
  void stop();

 private:
  void serve();
  std::string path_;
  Node& node_;
  const rt::CycleStats* stats_;
  int fd_ = -1;
  std::atomic<bool> run_{false};
  std::thread thread_;
};

}  // namespace delta::node
