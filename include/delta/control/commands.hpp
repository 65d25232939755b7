#pragma once
// What an operator's command did: the controller decides it in the cycle that takes the
// command (Controller::step, CycleOutput::outcome), so the answer is what happened, not
// what was hoped for. One outcome per command and cycle; texts are static.
//
// The rule behind "ok" and "refused": ok = once this cycle is through, the robot is in
// (or on its way to) the state the command asks for, whether this command moved it there
// or it already was; refused = it is not and will not be, and nothing was changed.
// A stop is therefore never refused: whatever the state, nothing moves after it.
//
//   state      start                       stop                          reset
//   idle       ok starting (boot, enable)  ok idle (nothing moves)       ok no-fault
//   booting    ok starting (already)       ok stopped (boot abandoned)   ok no-fault
//   enabling   ok starting (already)       ok stopped (drives disabled)  ok no-fault
//   running    ok running (already)        ok stopping (along the path)  ok no-fault
//   stopping   refused (stop under way)    ok stopping (already)         ok no-fault
//   stopped    ok resuming (poses again)   ok stopped (already)          ok no-fault
//   fault      refused (reset first)       ok fault (drives stopped)     ok reset | refused (cause persists)
// and a start while the daemon shuts down is refused.
#include <cstdint>

namespace delta::control {

enum class CommandOutcome : std::uint8_t {
  None,  ///< no command of this kind in the cycle
  // start
  Starting,          ///< idle -> booting: boot (if needed) and enable the drives, then follow
  AlreadyStarting,   ///< booting or enabling already
  AlreadyRunning,    ///< running: following the poses already
  Resuming,          ///< stopped -> running: following the poses from the start again
  StartWhileStopping,  ///< refused: a controlled stop is under way
  StartInFault,        ///< refused: in fault, reset first
  StartShuttingDown,   ///< refused: the daemon is shutting down
  StartOverridden,     ///< refused: a stop came in the same cycle
  // stop
  NothingToStop,     ///< idle: nothing is enabled
  BootAbandoned,     ///< booting -> idle: no drive is started or enabled
  EnableAbandoned,   ///< enabling -> idle: the drives are disabled
  Stopping,          ///< running -> stopping: controlled stop along the path
  AlreadyStopping,   ///< stopping already
  AlreadyStopped,    ///< stopped: holding already
  StopInFault,       ///< fault: the drives are quick-stopped or disabled already
  // reset
  NoFault,           ///< no fault to reset
  ResetDone,         ///< fault -> idle: fault reset sent to the drives
  ResetRefused,      ///< refused: the cause of the fault is still present
};

/// True for the outcomes that satisfy the command (see the rule above).
bool outcome_ok(CommandOutcome o) noexcept;
/// One word for scripts: "starting", "running", "resuming", "idle", "stopped",
/// "stopping", "fault", "no-fault", "reset" (ok outcomes) or "refused".
const char* outcome_word(CommandOutcome o) noexcept;
/// What happened, in words (e.g. "boot abandoned: no drive started or enabled").
const char* outcome_text(CommandOutcome o) noexcept;

}  // namespace delta::control
