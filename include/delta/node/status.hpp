#pragma once
// The daemon's status socket: a unix stream socket, one request line per connection,
// one reply, then the server closes. Requests (README "Operating the daemon" is the
// operator's contract):
//   status | status json     state, drives (NMT, CiA 402, last EMCY, errors), cycle
//                            statistics, bus load, fault and drop counters (text or one
//                            JSON object); an empty line is status
//   start | stop | reset     operator commands: taken by the next control cycle, which
//                            decides what they do (control/commands.hpp); the reply
//                            comes once it has
//   payload KG               the model's payload target [kg], a decimal number; the
//                            belief ramps to it at control.payload_rate
// Replies to commands, one line each:
//   ok WORD: TEXT (state S)      done, or already so (WORD: starting, running, resuming,
//                                idle, stopped, stopping, fault, no-fault, reset, payload)
//   refused: TEXT (state S)      not done in this state; nothing changed
//   error: TEXT                  not understood, not permitted, or not taken by the
//                                control loop in time (then withdrawn: nothing done)
// Who may command: root, the daemon's user, and members of the daemon's group, as primary
// group (SO_PEERCRED) or as a supplementary group in the group database (getgrouplist
// for the peer's user). Anyone who can connect may ask for the status (the socket is
// mode 0660).
//
// The server: one non-real-time thread (SCHED_OTHER) serving every connection with
// poll(): a silent or slow client never holds up another. At most `max_clients`
// connections at once (more are told "error: busy" and closed); a request line must
// come within `request_timeout_ms` of the connection, the reply must be taken within
// `reply_timeout_ms`; writes never block and never raise SIGPIPE (MSG_NOSIGNAL). One
// command at a time goes to the node, in arrival order; a command the control loop has
// not taken within `command_timeout_ms` of its arrival is withdrawn and answered so.
#include <sys/types.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "delta/node/node.hpp"
#include "delta/rt/stats.hpp"

namespace delta::node {

/// Text and JSON forms of the status (allocating; for the socket and tests).
std::string format_status_text(const NodeConfig& cfg, const NodeStatus& s, const rt::StatsSnapshot* stats);
std::string format_status_json(const NodeConfig& cfg, const NodeStatus& s, const rt::StatsSnapshot* stats);

/// Peer credentials of a request.
struct Peer {
  unsigned uid = 0;
  unsigned gid = 0;                 ///< primary group (SO_PEERCRED)
  std::vector<unsigned> groups{};   ///< supplementary groups of the peer's user (group database)
};

/// May `peer` command a daemon running as `owner` (uid, primary gid)? Root, the owner's
/// user, the owner's group as the peer's primary or one of its supplementary groups.
bool may_command(const Peer& peer, const Peer& owner) noexcept;

/// The groups of user `uid` in the group database (getgrouplist for its name, `gid`
/// included); empty if the user has no entry.
std::vector<unsigned> user_groups(unsigned uid, unsigned gid);

/// One request line, parsed (no I/O). Trailing '\r', '\n' and blanks are cut.
struct StatusRequest {
  enum class Kind : std::uint8_t { Status, StatusJson, Command, Payload, Invalid };
  Kind kind = Kind::Invalid;
  OperatorCommand command = OperatorCommand::None;
  double kg = 0.0;     ///< Payload: the value, finite (range checked by the node)
  std::string error;   ///< Invalid: the whole reply ("error: ...\n")
};
StatusRequest parse_status_request(std::string_view line);

/// The reply to a request that needs no control cycle (status, payload, errors,
/// refusals), or nullopt for a command the caller posts (Node::post_command) and answers
/// with format_command_reply() once a cycle took it.
std::optional<std::string> immediate_reply(const StatusRequest& r, bool allowed, Node& node,
                                           const rt::CycleStats* stats);
/// "ok WORD: TEXT (state S)\n" or "refused: TEXT (state S)\n".
std::string format_command_reply(const CommandResult& r);
/// A command no cycle took within `waited_ms`: withdrawn.
std::string format_withdrawn_reply(OperatorCommand c, std::int64_t waited_ms);

/// Parse + immediate_reply; a command is posted and the control cycle awaited by polling
/// (`wait_ms`, then withdrawn): for tests that cycle the node on another thread.
std::string handle_status_request(const std::string& line, const Peer& peer, const Peer& owner, Node& node,
                                  const rt::CycleStats* stats, std::int64_t wait_ms = 2000);

struct StatusServerOptions {
  std::size_t max_clients = 16;
  std::int64_t request_timeout_ms = 1000;
  std::int64_t reply_timeout_ms = 1000;
  std::int64_t command_timeout_ms = 2000;
  /// Where commands and their outcomes are logged (who, what, what happened); may be empty.
  std::function<void(bool warn, const std::string& line)> log;
};

class StatusServer {
 public:
  StatusServer(std::string path, Node& node, const rt::CycleStats* stats, StatusServerOptions opt = {});
  ~StatusServer();
  StatusServer(const StatusServer&) = delete;
  StatusServer& operator=(const StatusServer&) = delete;
  /// Creates the socket and starts the thread; false + error. A path that exists is
  /// taken over only if it is a stale socket (nobody listening); any other file, or a
  /// socket a process still serves, is refused.
  bool start(std::string& error);
  /// Stops the thread, closes every connection and removes the socket (if it is still
  /// the one this server made).
  void stop();

  [[nodiscard]] std::uint64_t accepted() const noexcept { return accepted_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t refused_busy() const noexcept { return busy_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t timed_out() const noexcept { return timed_out_.load(std::memory_order_relaxed); }

 private:
  void serve();
  std::string path_;
  Node& node_;
  const rt::CycleStats* stats_;
  StatusServerOptions opt_;
  int fd_ = -1;
  dev_t dev_ = 0;
  ino_t ino_ = 0;
  std::atomic<bool> run_{false};
  std::atomic<std::uint64_t> accepted_{0}, busy_{0}, timed_out_{0};
  std::thread thread_;
};

}  // namespace delta::node
