#pragma once
// Pose input frames: the interpolator sends the Cartesian target for cycle t(k+1) to
// the node over CAN. This header is the single source of truth for the layout; the
// DBC file config/pose_frames.dbc describes the same frames and a test checks that the
// two agree signal by signal.
//
// Classic CAN (all frames 8 bytes, Intel byte order, two's complement; byte 0 of
// every frame is the cycle counter, uint8, so the receiver can tell that the frames
// of one set belong together). Identifiers are base + offset:
//
//   base+0 POSE_X    counter u8 | x   int32 1 nm    | vx   int16 0.5 mm/s | flags u8
//   base+1 POSE_Y    counter u8 | y   int32 1 nm    | vy   int16 0.5 mm/s | reserved
//   base+2 POSE_Z    counter u8 | z   int32 1 nm    | vz   int16 0.5 mm/s | reserved
//   base+3 POSE_PHI  counter u8 | phi int32 1 urad  | phid int16 1 mrad/s | reserved
//   base+4 POSE_ACC  counter u8 | ax, ay, az int16 0.01 m/s^2 | phidd int8 10 rad/s^2
//
// Ranges: positions +-2.147 m, phi +-2147 rad, velocities +-16.38 m/s, phid
// +-32.77 rad/s, accelerations +-327.67 m/s^2, phidd +-1270 rad/s^2. POSE_ACC is sent
// only when flags bit 1 is set. Four position values of 32 bits and a counter in every
// frame do not fit two 8-byte frames, hence one frame per axis.
//
// CAN FD (one frame, 64 bytes, base+5 POSE_FD), full resolution:
//   bytes 0-1 counter u16, 2 flags u8, 3 reserved, 4-19 x, y, z [nm], phi [urad] int32,
//   20-35 vx, vy, vz [um/s], phid [urad/s] int32, 36-51 ax, ay, az [um/s^2],
//   phidd [urad/s^2] int32, 52-63 reserved (0).
//
// flags: bit 0 = velocities valid, bit 1 = accelerations valid. Without velocities the
// node differentiates the positions itself.
// The most negative value of every signed field (e.g. 0x80000000) means "not
// available": it decodes to NaN, and the encoder writes it for a NaN or infinite input,
// so a broken interpolator output reaches the node's NaN guard rather than a number.
//
// Pure functions and a small allocation-free assembler; no I/O.
#include <array>
#include <cstddef>
#include <cstdint>

#include "delta/canopen/frame.hpp"
#include "delta/model/trajectory.hpp"

namespace delta::control {

using canopen::CanFrame;

/// One decoded pose set. The sample's `t` is not carried on the bus (left at 0).
struct PoseMessage {
  std::uint16_t counter = 0;
  bool has_velocity = false;      ///< pd, phid valid (else zero)
  bool has_acceleration = false;  ///< pdd, phidd valid (else zero)
  model::CartesianSample sample;
};

enum class PoseFrameFormat : std::uint8_t { Classic, Fd };

struct PoseFrameLayout {
  std::uint32_t base_id = 0x1F0;  ///< 11-bit identifier of POSE_X; the set uses base..base+5
  PoseFrameFormat format = PoseFrameFormat::Classic;
};

/// Offsets of the frames from the base identifier.
enum PoseFrameIndex : std::uint8_t {
  kFrameX = 0,
  kFrameY = 1,
  kFrameZ = 2,
  kFramePhi = 3,
  kFrameAcc = 4,
  kFrameFd = 5,
  kPoseFrameCount = 6,
};

inline constexpr std::uint8_t kFlagVelocity = 0x01;
inline constexpr std::uint8_t kFlagAcceleration = 0x02;

/// The physical quantity a signal carries.
enum class PoseField : std::uint8_t {
  Counter, Flags, X, Y, Z, Phi, Vx, Vy, Vz, Phid, Ax, Ay, Az, Phidd,
};

struct PoseFrameSpec {
  const char* name;
  std::uint8_t offset;  ///< identifier = base + offset
  std::uint8_t length;  ///< data bytes
  bool fd;
};

/// One signal: Intel (little-endian) byte order, start bit = bit number of the LSB
/// counted as in DBC files (byte * 8 + bit). physical = raw * factor.
struct PoseSignalSpec {
  const char* name;
  std::uint8_t frame;  ///< PoseFrameIndex
  std::uint16_t start_bit;
  std::uint8_t bits;
  bool is_signed;
  double factor;
  const char* unit;
  PoseField field;
};

inline constexpr std::array<PoseFrameSpec, kPoseFrameCount> kPoseFrames{{
    {"POSE_X", kFrameX, 8, false},
    {"POSE_Y", kFrameY, 8, false},
    {"POSE_Z", kFrameZ, 8, false},
    {"POSE_PHI", kFramePhi, 8, false},
    {"POSE_ACC", kFrameAcc, 8, false},
    {"POSE_FD", kFrameFd, 64, true},
}};

inline constexpr std::array<PoseSignalSpec, 32> kPoseSignals{{
    // classic
    {"X_Counter", kFrameX, 0, 8, false, 1.0, "", PoseField::Counter},
    {"X_Pos", kFrameX, 8, 32, true, 1e-9, "m", PoseField::X},
    {"X_Vel", kFrameX, 40, 16, true, 5e-4, "m/s", PoseField::Vx},
    {"X_Flags", kFrameX, 56, 8, false, 1.0, "", PoseField::Flags},
    {"Y_Counter", kFrameY, 0, 8, false, 1.0, "", PoseField::Counter},
    {"Y_Pos", kFrameY, 8, 32, true, 1e-9, "m", PoseField::Y},
    {"Y_Vel", kFrameY, 40, 16, true, 5e-4, "m/s", PoseField::Vy},
    {"Z_Counter", kFrameZ, 0, 8, false, 1.0, "", PoseField::Counter},
    {"Z_Pos", kFrameZ, 8, 32, true, 1e-9, "m", PoseField::Z},
    {"Z_Vel", kFrameZ, 40, 16, true, 5e-4, "m/s", PoseField::Vz},
    {"Phi_Counter", kFramePhi, 0, 8, false, 1.0, "", PoseField::Counter},
    {"Phi_Pos", kFramePhi, 8, 32, true, 1e-6, "rad", PoseField::Phi},
    {"Phi_Vel", kFramePhi, 40, 16, true, 1e-3, "rad/s", PoseField::Phid},
    {"Acc_Counter", kFrameAcc, 0, 8, false, 1.0, "", PoseField::Counter},
    {"Acc_X", kFrameAcc, 8, 16, true, 1e-2, "m/s^2", PoseField::Ax},
    {"Acc_Y", kFrameAcc, 24, 16, true, 1e-2, "m/s^2", PoseField::Ay},
    {"Acc_Z", kFrameAcc, 40, 16, true, 1e-2, "m/s^2", PoseField::Az},
    {"Acc_Phi", kFrameAcc, 56, 8, true, 10.0, "rad/s^2", PoseField::Phidd},
    // FD
    {"Fd_Counter", kFrameFd, 0, 16, false, 1.0, "", PoseField::Counter},
    {"Fd_Flags", kFrameFd, 16, 8, false, 1.0, "", PoseField::Flags},
    {"Fd_X", kFrameFd, 32, 32, true, 1e-9, "m", PoseField::X},
    {"Fd_Y", kFrameFd, 64, 32, true, 1e-9, "m", PoseField::Y},
    {"Fd_Z", kFrameFd, 96, 32, true, 1e-9, "m", PoseField::Z},
    {"Fd_Phi", kFrameFd, 128, 32, true, 1e-6, "rad", PoseField::Phi},
    {"Fd_Vx", kFrameFd, 160, 32, true, 1e-6, "m/s", PoseField::Vx},
    {"Fd_Vy", kFrameFd, 192, 32, true, 1e-6, "m/s", PoseField::Vy},
    {"Fd_Vz", kFrameFd, 224, 32, true, 1e-6, "m/s", PoseField::Vz},
    {"Fd_Phid", kFrameFd, 256, 32, true, 1e-6, "rad/s", PoseField::Phid},
    {"Fd_Ax", kFrameFd, 288, 32, true, 1e-6, "m/s^2", PoseField::Ax},
    {"Fd_Ay", kFrameFd, 320, 32, true, 1e-6, "m/s^2", PoseField::Ay},
    {"Fd_Az", kFrameFd, 352, 32, true, 1e-6, "m/s^2", PoseField::Az},
    {"Fd_Phidd", kFrameFd, 384, 32, true, 1e-6, "rad/s^2", PoseField::Phidd},
}};

/// Counter modulus of a format (256 classic, 65536 FD).
constexpr std::uint32_t counter_modulus(PoseFrameFormat f) {
  return f == PoseFrameFormat::Classic ? 256u : 65536u;
}

/// True if `id` is base + offset for one of the layout's frames; sets `index`.
bool pose_frame_index(const PoseFrameLayout& L, std::uint32_t id, std::uint8_t& index);

/// Checks that the layout's identifiers are 11-bit, outside the identifiers CiA 301
/// restricts (0x000-0x07F, 0x101-0x180, 0x581-0x5FF, 0x601-0x67F, 0x6E0-0x6FF,
/// 0x701-0x7FF) and that none equals a COB-ID (EMCY, TPDO1-4, RPDO1-4, SDO,
/// heartbeat) of the given node ids or SYNC. Returns the first offending identifier
/// in `bad_id` on failure.
bool pose_ids_valid(const PoseFrameLayout& L, const std::uint8_t* node_ids, std::size_t n,
                    std::uint32_t& bad_id);

enum class PoseEncodeStatus : std::uint8_t {
  Ok,
  OutOfRange,  ///< a finite value beyond the field's range; nothing encoded
};

/// Encodes one pose set. Writes 4 or 5 classic frames, or 1 FD frame, into `out`
/// (room for 5) and returns the number written, or 0 with status OutOfRange.
/// Non-finite values are encoded as "not available".
std::size_t encode_pose(const PoseFrameLayout& L, const PoseMessage& m,
                        std::array<CanFrame, 5>& out, PoseEncodeStatus& status);

enum class PoseAssembleStatus : std::uint8_t {
  Complete,    ///< a full set with one counter was taken
  Incomplete,  ///< frames of a set are missing so far (kept for the next call)
  None,        ///< no pose frames held
};

/// Collects the frames of one set as they arrive; no allocation. push() every
/// received frame (non-pose frames are ignored), then take() once per cycle.
/// A frame whose counter differs from the set being collected starts a new set
/// (the partial one is dropped and counted).
class PoseFrameAssembler {
 public:
  PoseFrameAssembler() = default;
  explicit PoseFrameAssembler(const PoseFrameLayout& L) : layout_(L) {}

  /// Returns true if `f` was a pose frame of this layout (consumed).
  bool push(const CanFrame& f);
  /// Takes a complete set; `rx_time_ns` = latest timestamp of its frames.
  PoseAssembleStatus take(PoseMessage& out, std::uint64_t& rx_time_ns);
  void clear();

  [[nodiscard]] const PoseFrameLayout& layout() const { return layout_; }
  [[nodiscard]] std::uint64_t dropped_partial() const { return dropped_partial_; }
  [[nodiscard]] std::uint64_t malformed() const { return malformed_; }

 private:
  PoseFrameLayout layout_{};
  std::array<CanFrame, kPoseFrameCount> frames_{};
  std::uint8_t have_ = 0;  ///< bit per PoseFrameIndex
  std::uint16_t counter_ = 0;
  std::uint64_t dropped_partial_ = 0;
  std::uint64_t malformed_ = 0;
};

/// Decodes a complete set held as frames indexed by PoseFrameIndex (the FD frame alone,
/// or X, Y, Z, Phi and, when flagged, Acc). Returns false if a needed frame is absent
/// (bit clear in `have`) or the counters differ.
bool decode_pose(const PoseFrameLayout& L, const std::array<CanFrame, kPoseFrameCount>& frames,
                 std::uint8_t have, PoseMessage& out);

}  // namespace delta::control
