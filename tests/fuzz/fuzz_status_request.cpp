// Fuzz target: the status socket's request handling (node/status.hpp: parse_status_request,
// immediate_reply, handle_status_request), as StatusServer::serve feeds it: the bytes a
// peer sent, cut at the first newline, with the peer's credentials.
//
// Input: byte 0 picks the peer (root, the daemon's user, its group as primary, its group
// as a supplementary one, a stranger), byte 1 whether cycle statistics are attached; the
// rest is the request as read from the socket. The node is the daemon's
// (config/delta.yaml), configured, never cycled. Properties:
//  - every reply is non-empty, ends with a newline and starts with "state: " (status),
//    "{" (status json), "ok ", "refused: " or "error: ", and holds no NUL;
//  - a status reply is exactly what format_status_text / format_status_json give for
//    the node's status board (the request changes nothing a reader sees);
//  - the JSON reply has balanced braces and brackets outside strings and no raw control
//    character;
//  - a peer that is neither root nor the daemon's user nor in its group never gets "ok"
//    and never changes the payload target;
//  - "ok payload" means the line is "payload " and a decimal number (digits, '.', 'e',
//    '-' only: no hexadecimal, no trailing byte), finite and within [0, max_payload], and
//    the target is then exactly that number; any other reply leaves the target as it was;
//  - a command (start, stop, reset) that no cycle takes is withdrawn and says so: the
//    node's command slot is empty afterwards (nothing reaches a later cycle).
// deltactl's reply handling is three prefix tests, nothing to fuzz.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <string>

#include "delta/io/loopback.hpp"
#include "delta/node/config.hpp"
#include "delta/node/node.hpp"
#include "delta/node/status.hpp"
#include "delta/rt/stats.hpp"
#include "fuzz_input.hpp"

namespace {

using namespace delta;

struct World {
  node::NodeConfig cfg = node::load_node_config(DELTA_CONFIG_YAML);
  io::LoopbackBus bus{1, 64};
  std::unique_ptr<node::Node> node;
  rt::CycleStats stats;
  World() {
    node = std::make_unique<node::Node>(cfg, bus.port(0));
    std::string err;
    FUZZ_CHECK(node->configure(err));
  }
};

World& world() {
  static World w;
  return w;
}

bool starts(const std::string& s, const char* p) { return s.rfind(p, 0) == 0; }

/// Braces and brackets balanced outside strings, strings closed, no raw control byte
/// before the final newline.
bool json_shape_ok(const std::string& s) {
  int depth = 0;
  bool in_str = false, esc = false;
  for (std::size_t i = 0; i + 1 < s.size(); ++i) {
    const char c = s[i];
    if (static_cast<unsigned char>(c) < 0x20) return false;
    if (in_str) {
      if (esc) esc = false;
      else if (c == '\\') esc = true;
      else if (c == '"') in_str = false;
      continue;
    }
    if (c == '"') in_str = true;
    else if (c == '{' || c == '[') ++depth;
    else if (c == '}' || c == ']') {
      if (--depth < 0) return false;
    }
  }
  return depth == 0 && !in_str;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  World& w = world();
  fuzz::Input in(data, size);
  const node::Peer owner{1000, 1000, {}};
  const node::Peer peers[5] = {{0, 0, {}}, {1000, 5, {}}, {7, 1000, {}}, {8, 8, {8, 1000}}, {4242, 4242, {4242, 7}}};
  const node::Peer peer = peers[in.u8() % 5];
  const bool allowed = peer.uid == 0 || peer.uid == owner.uid || peer.gid == owner.gid || peer.uid == 8;
  FUZZ_CHECK(node::may_command(peer, owner) == allowed);
  const rt::CycleStats* stats = in.flag() ? &w.stats : nullptr;
  std::string raw(reinterpret_cast<const char*>(data) + (size - in.remaining()), in.remaining());
  const std::string line = raw.substr(0, raw.find('\n'));  // as StatusServer::serve

  const double before = w.node->controller().payload_target();
  const std::string reply = node::handle_status_request(line, peer, owner, *w.node, stats, 0);

  FUZZ_CHECK(!reply.empty() && reply.back() == '\n');
  FUZZ_CHECK(reply.find('\0') == std::string::npos);
  FUZZ_CHECK(starts(reply, "state: ") || starts(reply, "{") || starts(reply, "ok ") || starts(reply, "refused: ") ||
             starts(reply, "error: "));
  if (starts(reply, "state: ") || starts(reply, "{")) {
    auto st = std::make_unique<node::NodeStatus>();
    w.node->read_status(*st);
    std::unique_ptr<rt::StatsSnapshot> snap;
    if (stats != nullptr) {
      snap = std::make_unique<rt::StatsSnapshot>();
      stats->snapshot(*snap);
    }
    const bool json = starts(reply, "{");
    FUZZ_CHECK(reply == (json ? node::format_status_json(w.cfg, *st, snap.get())
                              : node::format_status_text(w.cfg, *st, snap.get())));
    if (json) FUZZ_CHECK(json_shape_ok(reply));
  }
  const double after = w.node->controller().payload_target();
  if (!allowed) {
    FUZZ_CHECK(!starts(reply, "ok "));
    FUZZ_CHECK(after == before);
  }
  const node::StatusRequest req = node::parse_status_request(line);
  if (starts(reply, "ok payload")) {
    FUZZ_CHECK(req.kind == node::StatusRequest::Kind::Payload);
    // The number as the handler must have read it: after "payload ", trailing blanks cut.
    std::string t = line;
    while (!t.empty() && (t.back() == '\n' || t.back() == '\r' || t.back() == ' ')) t.pop_back();
    FUZZ_CHECK(starts(t, "payload "));  // the command word, then the number
    const std::string arg = t.substr(8);
    FUZZ_CHECK(!arg.empty() && arg.find_first_not_of("0123456789.eE-") == std::string::npos);
    char* end = nullptr;
    const double kg = std::strtod(arg.c_str(), &end);
    FUZZ_CHECK(end == arg.c_str() + arg.size());
    FUZZ_CHECK(std::isfinite(kg) && kg >= 0.0 && kg <= w.cfg.control.max_payload);
    FUZZ_CHECK(after == kg && req.kg == kg);
  } else {
    FUZZ_CHECK(after == before);
  }
  if (req.kind == node::StatusRequest::Kind::Command && allowed) {
    FUZZ_CHECK(starts(reply, "error: ") && reply.find("withdrawn, nothing done") != std::string::npos);
  }
  // Nothing is left in the node's command slot for a later cycle.
  const std::uint32_t probe = w.node->post_command(node::OperatorCommand::Stop);
  FUZZ_CHECK(probe != 0 && w.node->withdraw_command(probe));
  return 0;
}
