#include "delta/control/commands.hpp"

namespace delta::control {

bool outcome_ok(CommandOutcome o) noexcept {
  switch (o) {
    case CommandOutcome::None:
    case CommandOutcome::StartWhileStopping:
    case CommandOutcome::StartInFault:
    case CommandOutcome::StartShuttingDown:
    case CommandOutcome::StartOverridden:
    case CommandOutcome::ResetRefused: return false;
    default: return true;
  }
}

const char* outcome_word(CommandOutcome o) noexcept {
  switch (o) {
    case CommandOutcome::Starting:
    case CommandOutcome::AlreadyStarting: return "starting";
    case CommandOutcome::AlreadyRunning: return "running";
    case CommandOutcome::Resuming: return "resuming";
    case CommandOutcome::NothingToStop: return "idle";
    case CommandOutcome::BootAbandoned:
    case CommandOutcome::EnableAbandoned:
    case CommandOutcome::AlreadyStopped: return "stopped";
    case CommandOutcome::Stopping:
    case CommandOutcome::AlreadyStopping: return "stopping";
    case CommandOutcome::StopInFault: return "fault";
    case CommandOutcome::NoFault: return "no-fault";
    case CommandOutcome::ResetDone: return "reset";
    default: return "refused";
  }
}

const char* outcome_text(CommandOutcome o) noexcept {
  switch (o) {
    case CommandOutcome::None: return "not taken";
    case CommandOutcome::Starting: return "booting and enabling the drives, then following the poses";
    case CommandOutcome::AlreadyStarting: return "the drives are booting or enabling already";
    case CommandOutcome::AlreadyRunning: return "following the poses already";
    case CommandOutcome::Resuming: return "following the poses again from the start";
    case CommandOutcome::StartWhileStopping: return "a controlled stop is under way; start again once stopped";
    case CommandOutcome::StartInFault: return "in fault; reset first";
    case CommandOutcome::StartShuttingDown: return "the daemon is shutting down";
    case CommandOutcome::StartOverridden: return "a stop came in the same cycle";
    case CommandOutcome::NothingToStop: return "nothing is enabled";
    case CommandOutcome::BootAbandoned: return "boot abandoned: no drive started or enabled";
    case CommandOutcome::EnableAbandoned: return "enabling abandoned: the drives are disabled";
    case CommandOutcome::Stopping: return "controlled stop along the path, then holding";
    case CommandOutcome::AlreadyStopping: return "a controlled stop is under way already";
    case CommandOutcome::AlreadyStopped: return "holding already";
    case CommandOutcome::StopInFault: return "in fault: the drives are quick-stopped or disabled already";
    case CommandOutcome::NoFault: return "no fault to reset";
    case CommandOutcome::ResetDone: return "fault reset sent to the drives; idle";
    case CommandOutcome::ResetRefused: return "the cause of the fault is still present (deltactl status names it)";
  }
  return "?";
}

}  // namespace delta::control
