// delta-eds: a drive's electronic data sheet (CiA 306) read and checked offline, with the
// same code deltactd runs at start (canopen/eds.hpp, canopen/eds_check.hpp).
//
//   delta-eds check FILE.eds                      the file read: identity, objects, or the
//                                                 first error as FILE:LINE: reason
//   delta-eds check FILE.eds --config ROBOT.yaml  every drive of the configuration that names
//                                                 FILE.eds in drives[].eds (all drives when
//                                                 none does) checked against it: the boot's
//                                                 SDO transfers in order, what each writes,
//                                                 and each refusal as EDS:LINE: object: reason
//   ... --drive NAME                              only that drive (its name or node id)
//
// Exit 0: the file reads (and every drive checked passes); 1: a drive is refused; 2: the
// file or the configuration cannot be read.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "delta/canopen/boot.hpp"
#include "delta/canopen/eds.hpp"
#include "delta/canopen/eds_check.hpp"
#include "delta/node/config.hpp"

using namespace delta::canopen;

namespace {

std::string hex8(const DictValue& v) {
  if (!v.present) return "(none)";
  char b[16];
  std::snprintf(b, sizeof b, "0x%08llX", static_cast<unsigned long long>(v.constant.magnitude));
  return b;
}

void print_summary(const Dictionary& d) {
  std::size_t subs = 0, mappable = 0;
  for (const Object& o : d.objects) {
    subs += o.subs.size();
    for (const SubObject& s : o.subs) mappable += s.pdo_mapping ? 1 : 0;
  }
  std::printf("%s: %s %s, vendor %s, product %s, revision %s; %zu objects (%zu sub-indices, %zu mappable), "
              "%u RPDOs, %u TPDOs\n",
              d.file.c_str(), d.device.vendor_name.empty() ? "(no vendor name)" : d.device.vendor_name.c_str(),
              d.device.product_name.empty() ? "(no product name)" : d.device.product_name.c_str(),
              hex8(d.device.vendor_number).c_str(), hex8(d.device.product_number).c_str(),
              hex8(d.device.revision_number).c_str(), d.objects.size(), subs, mappable, d.device.rx_pdos,
              d.device.tx_pdos);
}

bool same_file(const std::string& a, const std::string& b) {
  std::error_code e1, e2;
  const bool eq = std::filesystem::equivalent(a, b, e1);
  return !e1 && !e2 && eq;
}

/// One drive against the EDS: the boot in order, then the refusals. True if it passes.
bool check_drive(const Dictionary& eds, const delta::node::NodeConfig& cfg, std::size_t i) {
  const DriveConfig& d = cfg.master.drives[i];
  const BootPlan plan = delta::node::boot_plan(cfg, i);
  const EdsCheck r = check_against_eds(eds, d, plan);
  std::printf("\n%s (node %u): %zu SDO transfers at boot\n", cfg.drive_names[i].c_str(), d.node_id, r.ops.size());
  std::printf("  %3s %-5s %-44s %-20s %-26s %s\n", "#", "", "object", "EDS type", "value", "check");
  std::size_t n = 0;
  for (const EdsCheckedOp& c : r.ops) {
    ++n;
    std::string verdict = c.ok ? "ok" : "REFUSED";
    if (!c.note.empty()) verdict += " (" + c.note + ")";
    std::string where = c.line > 0 ? " line " + std::to_string(c.line) : "";
    std::printf("  %3zu %-5s %-44s %-20s %-26s %s%s\n", n, c.op.req.write ? "write" : "read", c.object.substr(0, 44).c_str(),
                c.type.empty() ? "-" : c.type.c_str(), c.value.c_str(), verdict.c_str(), where.c_str());
  }
  for (const EdsFinding& f : r.findings) std::printf("  refused: %s\n", f.message(eds).c_str());
  std::printf("  %s: %s\n", cfg.drive_names[i].c_str(),
              r.ok() ? "passes" : (std::to_string(r.findings.size()) + " finding(s): deltactd refuses to start").c_str());
  return r.ok();
}

int run_check(const std::string& file, const std::string& config, const std::string& only) {
  Dictionary eds;
  try {
    eds = load_eds(file);
  } catch (const EdsError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
  print_summary(eds);
  if (config.empty()) return 0;
  delta::node::NodeConfig cfg;
  try {
    cfg = delta::node::load_node_config(config, false);
  } catch (const delta::config::ConfigError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
  std::vector<std::size_t> drives;
  for (std::size_t i = 0; i < cfg.master.drive_count; ++i)
    if (!cfg.eds_path[i].empty() && same_file(cfg.eds_path[i], file)) drives.push_back(i);
  const bool named = !drives.empty();
  if (!named)
    for (std::size_t i = 0; i < cfg.master.drive_count; ++i) drives.push_back(i);
  if (!only.empty()) {
    std::vector<std::size_t> pick;
    for (std::size_t i = 0; i < cfg.master.drive_count; ++i)
      if (cfg.drive_names[i] == only || std::to_string(cfg.master.drives[i].node_id) == only) pick.push_back(i);
    if (pick.empty()) {
      std::fprintf(stderr, "%s: no drive named or with node id '%s'\n", config.c_str(), only.c_str());
      return 2;
    }
    drives = pick;
  }
  std::printf("%s: %zu drive(s) checked (%s)\n", config.c_str(), drives.size(),
              named ? "those whose drives[].eds is this file" : "no drive names this file in drives[].eds: all");
  bool ok = true;
  for (const std::size_t i : drives) ok = check_drive(eds, cfg, i) && ok;
  return ok ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Electronic data sheets (CiA 306): read one, check a configuration's boot against it"};
  app.require_subcommand(1);
  auto* check = app.add_subcommand("check", "read FILE.eds; with --config, check what the node would do at boot");
  std::string file, config, drive;
  check->add_option("file", file, "the EDS file")->required();
  check->add_option("--config", config, "a node configuration (YAML)");
  check->add_option("--drive", drive, "only this drive (name or node id)");
  CLI11_PARSE(app, argc, argv);
  return run_check(file, config, drive);
}
