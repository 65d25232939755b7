#!/usr/bin/python3
"""Writes the seed corpus of every fuzz target into tests/fuzz/corpus/<target>/.

The seeds are valid (and a few nearly valid) inputs in each target's input format, so
libFuzzer starts from frames and files the node really meets: the configuration file
of config/, trajectory files, the CANopen frames of a drive's boot and cycle, pose
frame sets. Frame records and operation codes follow tests/fuzz/fuzz_input.hpp and the
switch in each fuzz_<target>.cpp. Deterministic: run it again and nothing changes.

    /usr/bin/python3 tools/fuzz/make_corpus.py
"""
import math
import pathlib
import shutil
import struct

ROOT = pathlib.Path(__file__).resolve().parents[2]
OUT = ROOT / "tests" / "fuzz" / "corpus"

FD, BRS, RTR, ERR, EXT = 0x01, 0x02, 0x04, 0x08, 0x10


def frame(can_id, data=b"", flags=0):
    """One frame record: id u32 | flags u8 | len u8 | data."""
    return struct.pack("<IBB", can_id, flags, len(data)) + bytes(data)


def u8(v):
    return struct.pack("<B", v & 0xFF)


def u16(v):
    return struct.pack("<H", v & 0xFFFF)


def u32(v):
    return struct.pack("<I", v & 0xFFFFFFFF)


# ---- CiA 301 frames (the layouts of canopen/cia301.hpp) ------------------------------
def nmt(cmd, node):
    return frame(0x000, bytes([cmd, node]))


def heartbeat(node, state):
    return frame(0x700 + node, bytes([state]))


def emcy(node, code, reg, vendor=b"\0" * 5):
    return frame(0x080 + node, u16(code) + bytes([reg]) + vendor)


def sdo(cob, cmd, index, sub, value=0):
    return frame(cob, bytes([cmd]) + u16(index) + bytes([sub]) + u32(value))


def sdo_download(node, index, sub, value, size):
    return sdo(0x600 + node, (1 << 5) | ((4 - size) << 2) | 0x03, index, sub, value)


def sdo_upload(node, index, sub):
    return sdo(0x600 + node, 2 << 5, index, sub)


def sdo_upload_response(node, index, sub, value, size):
    return sdo(0x580 + node, (2 << 5) | ((4 - size) << 2) | 0x03, index, sub, value)


def sdo_download_response(node, index, sub):
    return sdo(0x580 + node, 3 << 5, index, sub)


def sdo_abort(cob, index, sub, code):
    return sdo(cob, 4 << 5, index, sub, code)


def write(target, name, data):
    d = OUT / target
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(data if isinstance(data, bytes) else data.encode())


# ---- config_yaml ---------------------------------------------------------------------
def config_yaml():
    base = (ROOT / "config" / "delta.yaml").read_text()
    write("config_yaml", "delta.yaml", base)
    flow = ("robot: {geometry: {r_a: 0.2, r_b: 0.045, l_a: 0.35, l_b: 0.8899, "
            "theta_deg: [0, 120, 240], l_TP: 0.03, l_TO: 0.0}, inertia: {m_P: 0.13107, "
            "m_BC: 0.071477, Theta_BC: 0.0065928, m_T: 0.4214, Theta_T: 0.020445, "
            "Theta_Tphi: 0.0007144, m_AB: 0.9109892, l_AB: 0.1069968}}\nmodel: {reduction: 3}\n")
    write("config_yaml", "flow.yaml", flow)
    write("config_yaml", "unknown_key.yaml", base.replace("robot:", "robto:", 1))
    write("config_yaml", "bad_number.yaml", base.replace("0.200", "'0.200'", 1))
    write("config_yaml", "out_of_range.yaml", base.replace("reduction: 0", "reduction: 7", 1))
    write("config_yaml", "short_rod.yaml", base.replace("0.8899", "0.01", 1))
    write("config_yaml", "anchors.yaml",
          "robot: &r\n  geometry: &g {r_a: 1}\n  inertia: *g\nmodel: *r\nbus: [*g, *r]\n")
    write("config_yaml", "malformed.yaml", "robot:\n  geometry: {r_a: [1, 2\n  l_a: :\n")
    write("config_yaml", "sections.yaml",
          "bus: {interface: vcan0, bitrate: 1000000}\ndrives:\n  - {node: 1}\n  - {node: 2}\n"
          "limits: {q: [-1.5, 1.5]}\nlogging: {level: info}\n")


# ---- trajectory_csv ------------------------------------------------------------------
def csv_rows(n, with_derivatives):
    rows = []
    for k in range(n):
        t = k * 0.002
        x, y, z = 0.05 * math.sin(2 * math.pi * t), 0.05 * math.cos(2 * math.pi * t), -0.8
        row = [t, x, y, z, 0.0]
        if with_derivatives:
            w = 2 * math.pi
            row += [0.05 * w * math.cos(w * t), -0.05 * w * math.sin(w * t), 0.0, 0.0,
                    -0.05 * w * w * math.sin(w * t), -0.05 * w * w * math.cos(w * t), 0.0, 0.0]
        rows.append(",".join("%.17g" % v for v in row))
    return rows


def trajectory_csv():
    write("trajectory_csv", "plain.csv", "t,x,y,z,phi\n" + "\n".join(csv_rows(6, False)) + "\n")
    hdr = "t,x,y,z,phi,xd,yd,zd,phid,xdd,ydd,zdd,phidd"
    write("trajectory_csv", "derivatives.csv", hdr + "\n" + "\n".join(csv_rows(4, True)) + "\n")
    write("trajectory_csv", "crlf_spaces.csv",
          " phi , z ,y,x, t\r\n0, -0.8 , 0, 0.01, 0\r\n0.5, -0.8, 0, 0.02, 0.002\r\n\r\n")
    write("trajectory_csv", "not_increasing.csv", "t,x,y,z,phi\n0,0,0,-0.8,0\n0,0,0,-0.8,0\n")
    write("trajectory_csv", "bad_field.csv", "t,x,y,z,phi\n0,0,nan,-0.8,0\n0.1,1e999,0,-0.8,0\n")
    write("trajectory_csv", "bad_header.csv", "t,x,y,z,phi,x\n0,0,0,0,0,0\n")
    write("trajectory_csv", "partial_derivatives.csv", "t,x,y,z,phi,xd\n0,0,0,-0.8,0,1\n")
    write("trajectory_csv", "empty_line.csv", "t,x,y,z,phi\n0,0,0,-0.8,0\n\n0.1,0,0,-0.8,0\n")


# ---- canopen_codecs ------------------------------------------------------------------
def canopen_codecs():
    write("canopen_codecs", "nmt.bin", nmt(0x01, 0) + nmt(0x82, 3) + nmt(0x80, 127))
    write("canopen_codecs", "heartbeat.bin",
          heartbeat(1, 0x00) + heartbeat(2, 0x05) + heartbeat(3, 0x7F) + heartbeat(4, 0x84))
    write("canopen_codecs", "emcy.bin",
          emcy(1, 0x8611, 0x20) + emcy(2, 0x2310, 0x03, b"\1\2\3\4\5") + emcy(3, 0x0000, 0))
    write("canopen_codecs", "sdo_requests.bin",
          sdo_download(1, 0x6060, 0, 8, 1) + sdo_download(2, 0x1017, 0, 20, 2) +
          sdo_download(3, 0x1600, 1, 0x60400010, 4) + sdo_upload(4, 0x1018, 1) +
          sdo_abort(0x605, 0x6502, 0, 0x05040000))
    write("canopen_codecs", "sdo_responses.bin",
          sdo_upload_response(1, 0x1018, 1, 0xDE1, 4) + sdo_upload_response(2, 0x6061, 0, 8, 1) +
          sdo_download_response(3, 0x6060, 0) + sdo_abort(0x584, 0x6502, 0, 0x06020000) +
          sdo(0x581, 0x42, 0x1000, 0, 0x20192))  # upload response, size not indicated
    write("canopen_codecs", "statuswords.bin",
          frame(0x181, u16(0x0240) + u32(1000)) + frame(0x182, u16(0x0627) + u32(0)) +
          frame(0x183, u16(0x0608) + u32(5)) + frame(0x184, u16(0x0607) + u32(7)))
    # Controller error frames: bus-off, controller (error passive), protocol, counters.
    write("canopen_codecs", "error_frames.bin",
          frame(0x040, bytes(8), ERR) + frame(0x004 | 0x200, bytes([0, 0x20, 0, 0, 0, 0, 128, 3]), ERR) +
          frame(0x008, bytes([0, 0, 0x08, 0x0A, 0, 0, 0, 0]), ERR) + frame(0x020, b"", ERR))
    write("canopen_codecs", "odd.bin",
          frame(0x700, b"\x05") + frame(0x080, b"") + frame(0x601, bytes(8), RTR) +
          frame(0x581, bytes(8), FD | BRS) + frame(0x12345678, bytes(8), EXT))


# ---- pdo -----------------------------------------------------------------------------
# Entry selectors: index into kObjects of fuzz_pdo.cpp.
OBJ = {0x6040: 0, 0x6060: 1, 0x607A: 2, 0x60FF: 3, 0x60B1: 4, 0x60B2: 5, 0x6071: 6, 0x6072: 7,
       0x6041: 8, 0x6061: 9, 0x6064: 10, 0x606C: 11, 0x6077: 12, 0x60F4: 13, 0x603F: 14, 0x0005: 15}


def mapping(objs, fd=False):
    return u8((0x80 if fd else 0) | len(objs)) + bytes(OBJ[o] for o in objs)


def pdo():
    tail = u8(1) + u8(1)  # pdo_config_writes: PDO number selector, full capacity
    write("pdo", "rpdo1_csp.bin", mapping([0x6040, 0x607A]) + tail +
          frame(0x201, u16(0x000F) + u32(123456)) + frame(0x201, u16(0x0006) + u32(0xFFFFFFFF)))
    write("pdo", "rpdo2_offsets.bin", mapping([0x60B1, 0x60B2]) + tail +
          frame(0x301, u32(-2000) + u16(-150)))
    write("pdo", "tpdo1.bin", mapping([0x6041, 0x6064]) + tail +
          frame(0x181, u16(0x0627) + u32(42)) + frame(0x181, u16(0x0627)))  # second one short
    write("pdo", "tpdo2.bin", mapping([0x606C, 0x6077]) + tail + frame(0x281, u32(99) + u16(5) + b"\0\0"))
    write("pdo", "fd_all.bin",
          mapping([0x6041, 0x6061, 0x6064, 0x606C, 0x6077, 0x60F4, 0x603F], fd=True) + tail +
          frame(0x181, bytes(range(16)) + bytes(4), FD | BRS))
    # A raw entry (selector bit 7): vendor object 0x2000:01, 8 bits; then a padded frame.
    write("pdo", "raw_entry.bin", u8(2) + u8(OBJ[0x6040]) + u8(0x80) + u16(0x2000) + u8(1) + u8(8) +
          tail + frame(0x181, b"\x06\x00\x07"))


# ---- sdo_client ----------------------------------------------------------------------
# Operations of fuzz_sdo_client.cpp: 0 submit, 1 frame, 2 respond, 3 poll, 4 take, 5 clear.
def sc_submit(index, sub, write_, value=0, size=4, data=b""):
    # size 1..4: the short form (flag 1), else the long one (1..64 bytes of data follow)
    short = size <= 4
    head = u8(0) + u16(index) + u8(sub) + u8(1 if write_ else 0) + u32(value) + u8(1 if short else 0) + u8(size - 1)
    body = data.ljust(size, b"\0")[:size]
    return head + body


def sc_poll(us):
    return u8(3) + u16(us)


def sc_respond(how, *fields):
    # The response depends on the client's last frame (fuzz_sdo_client.cpp, case 2):
    #   upload initiate: how % 3: 0 expedited (u32 value, u8 size-1), 1 segmented (u8 size;
    #     bit 3: size not indicated), 2 abort (u32 code); bits 4, 5: a fuzzed index / sub
    #   upload segment request: u8 n, n bytes; bit 0 last; bits 6 and 7: wrong toggle
    #   download initiate: how % 4 == 3 abort (u32 code), else the acknowledgement
    #   download segment: the acknowledgement; bits 6 and 7: wrong toggle
    return u8(2) + u8(how) + b"".join(fields)


def sdo_client():
    head = u8(2) + u16(20000)  # node 3, 20 ms time-out
    take = u8(4)
    write("sdo_client", "read_write.bin", head +
          sc_submit(0x1018, 1, False) + sc_submit(0x6060, 0, True, 8, 1) + sc_poll(100) +
          sc_respond(0, u32(0xDE1), u8(3)) + take + sc_poll(100) + sc_respond(1) + take)
    write("sdo_client", "abort_timeout.bin", head +
          sc_submit(0x6502, 0, False) + sc_submit(0x1017, 0, True, 20, 2) + sc_poll(10) +
          sc_respond(2, u32(0x06020000)) + take + sc_poll(10) + sc_poll(30000) + take + sc_poll(10))
    write("sdo_client", "mismatch.bin", head + sc_submit(0x1600, 1, True, 0x60400010, 4) + sc_poll(1) +
          sc_respond(0x11, u16(0x1601)) + take + sc_poll(1) + u8(1) + frame(0x583, bytes(8)) + u8(1) + take)
    many = head + b"".join(sc_submit(0x2000 + k, k, k % 2 == 1, k, 1 + k % 4) for k in range(18))
    many += b"".join(sc_poll(5) + sc_respond(k % 2) for k in range(18)) + take * 18 + u8(5)
    write("sdo_client", "queue_full.bin", many)
    # A 38-byte string read in six segments, then a 20-byte write in three.
    name = b"delta-ct simulated CiA 402 servo drive"
    up = head + sc_submit(0x1008, 0, False) + sc_poll(10) + sc_respond(1, u8(len(name)))
    for k in range(0, len(name), 7):
        part = name[k:k + 7]
        up += sc_poll(10) + sc_respond(1 if k + 7 >= len(name) else 0, u8(len(part)), part)
    write("sdo_client", "segmented_upload.bin", up + take)
    down = head + sc_submit(0x2010, 0, True, 0, 20, b"crank one, left side") + sc_poll(10) + sc_respond(0)
    for _ in range(3):
        down += sc_poll(10) + sc_respond(0)
    write("sdo_client", "segmented_download.bin", down + take)
    # A wrong toggle bit in the second upload segment, and in a download acknowledgement.
    bad = head + sc_submit(0x1009, 0, False) + sc_poll(10) + sc_respond(1, u8(14)) + sc_poll(10) + \
        sc_respond(0, u8(7), b"abcdefg") + sc_poll(10) + sc_respond(0xC0, u8(7), b"hijklmn") + take
    bad += sc_submit(0x2010, 0, True, 0, 9, b"123456789") + sc_poll(10) + sc_respond(0) + sc_poll(10) + \
        sc_respond(0xC0) + take
    write("sdo_client", "wrong_toggle.bin", bad)


# ---- sim_drive -----------------------------------------------------------------------
# Operations of fuzz_sim_drive.cpp: 0 raw frame, 1 SDO download, 2 SDO upload, 3 NMT,
# 4 SYNC, 5 RPDO, 6 tick, 7 substeps. Object selectors: index into its kObjects table.
SIM_OBJ = [0x1000, 0x1001, 0x1006, 0x1016, 0x1017, 0x1018, 0x1029, 0x1400, 0x1401, 0x1402, 0x1403,
           0x1600, 0x1601, 0x1602, 0x1603, 0x1800, 0x1801, 0x1802, 0x1803, 0x1A00, 0x1A01, 0x1A02,
           0x1A03, 0x603F, 0x6040, 0x6041, 0x605A, 0x6060, 0x6061, 0x6062, 0x6064, 0x6065, 0x606C,
           0x6071, 0x6072, 0x6076, 0x6077, 0x607A, 0x6085, 0x60B1, 0x60B2, 0x60F4, 0x6502, 0x2000]


def sd_write(index, sub, value, size):
    return u8(1) + u8(SIM_OBJ.index(index)) + u8(sub) + u32(value) + u8(size - 1)


def sd_read(index, sub):
    return u8(2) + u8(SIM_OBJ.index(index)) + u8(sub)


def sd_rpdo(n, data):
    return u8(5) + frame(0, data) + u8(n)


def sim_drive():
    node = 3
    head = u8(0) + u8(2)  # no SYNC-loss fault, extrapolating interpolator
    identity = b"".join(sd_read(0x1018, s) for s in range(5)) + sd_read(0x6502, 0) + sd_read(0x1000, 0)
    csp_map = (sd_write(0x6060, 0, 8, 1) +
               sd_write(0x1400, 1, 0x80000200 + node, 4) + sd_write(0x1600, 0, 0, 1) +
               sd_write(0x1600, 1, 0x60400010, 4) + sd_write(0x1600, 2, 0x607A0020, 4) +
               sd_write(0x1600, 0, 2, 1) + sd_write(0x1400, 2, 1, 1) + sd_write(0x1400, 1, 0x200 + node, 4) +
               sd_write(0x1800, 1, 0x80000180 + node, 4) + sd_write(0x1A00, 0, 0, 1) +
               sd_write(0x1A00, 1, 0x60410010, 4) + sd_write(0x1A00, 2, 0x60640020, 4) +
               sd_write(0x1A00, 0, 2, 1) + sd_write(0x1800, 1, 0x180 + node, 4) +
               sd_write(0x1017, 0, 20, 2) + sd_write(0x1016, 1, (127 << 16) | 100, 4))
    start = u8(3) + u8(0) + u8(1)  # NMT start, this node
    cycle = lambda cw, pos: sd_rpdo(0, u16(cw) + u32(pos)) + u8(4) + u8(7) + u8(7) + u8(6) + u16(2000)
    enable = cycle(0x06, 0) + cycle(0x07, 0) + cycle(0x0F, 0)
    move = b"".join(cycle(0x0F, 200 * k) for k in range(10))
    write("sim_drive", "identity.bin", head + identity)
    write("sim_drive", "csp_enable_move.bin", head + csp_map + start + enable + move)
    write("sim_drive", "quick_stop.bin", head + csp_map + start + enable + move + cycle(0x02, 2000) +
          u8(7) + u8(15) + u8(4))
    cst = (sd_write(0x6060, 0, 10, 1) + sd_write(0x1400, 1, 0x80000200 + node, 4) +
           sd_write(0x1600, 0, 0, 1) + sd_write(0x1600, 1, 0x60400010, 4) +
           sd_write(0x1600, 2, 0x60710010, 4) + sd_write(0x1600, 0, 2, 1) +
           sd_write(0x1400, 1, 0x200 + node, 4))
    torque = b"".join(sd_rpdo(0, u16(cw) + u16(t)) + u8(4) + u8(7) + u8(7) for cw, t in
                      [(6, 0), (7, 0), (0xF, 100), (0xF, 500), (0xF, -500)])
    write("sim_drive", "cst.bin", head + cst + start + torque)
    faults = (sd_write(0x6065, 0, 10, 4) + start + enable + move + u8(6) + u16(60000) +
              cycle(0x80, 0) + sd_write(0x6040, 0, 0x80, 2) + sd_read(0x603F, 0))
    write("sim_drive", "following_error.bin", head + csp_map + faults)
    bad = (sd_write(0x1600, 1, 0x12340010, 4) + sd_write(0x1400, 1, 0x201, 4) +
           sd_write(0x6041, 0, 1, 2) + u8(2) + u8(0x80) + u16(0x5FFF) + u8(0) +
           u8(0) + frame(0x600 + node, bytes([0x00, 0, 0, 0, 0, 0, 0, 0])) +
           u8(3) + u8(3) + u8(1) + u8(3) + u8(4) + u8(1))  # NMT reset node
    write("sim_drive", "aborts_resets.bin", head + bad)


# ---- master --------------------------------------------------------------------------
# Operations of fuzz_master.cpp: 0 step, 1 many steps, 2 frame, 3 frame on a drive's
# COB-ID, 4 drop, 5 corrupt, 6 command, 7/8 setpoint.
def m_steps(n):
    return u8(1) + u8(n - 1)


def m_cmd(sel, nmt_sel=0, node=0):
    out = u8(6) + u8(sel)
    if sel % 8 >= 6:
        out += u8(nmt_sel) + u8(node)
    return out


def m_setpoint(i, q_mrad, qd_mrad, tau_mNm):
    enc = lambda v: u8(3) + u16(v)  # selector 3: value = int16 * 1e-3
    return u8(7) + u8(i) + enc(q_mrad) + enc(qd_mrad) + enc(tau_mNm)


def master():
    booted, fresh = u8(1), u8(0)
    run = b"".join(m_steps(64) for _ in range(3))
    write("master", "boot.bin", fresh + run + run)
    enable = m_cmd(0) + m_steps(40)
    track = b"".join(m_setpoint(i, 10 * k, 100, 500) + u8(0) + u8(0) for k in range(20) for i in range(4))
    write("master", "enable_track.bin", booted + enable + track)
    write("master", "quick_stop.bin", booted + enable + track + m_cmd(2) + m_steps(30) + m_cmd(1 | 0x20))
    lossy = booted + enable + u8(4) + u8(5) + m_steps(10) + u8(5) + u8(3) + u8(0x40) + u8(1) + m_steps(20)
    write("master", "lossy.bin", lossy)
    inj = booted + enable
    inj += u8(3) + frame(0, bytes([0]), 0) + u8(6 + 8 * 1)           # boot-up of node 2 mid-run
    inj += u8(3) + frame(0, u16(0x8611) + bytes(6)) + u8(0)          # EMCY following error node 1
    inj += u8(3) + frame(0, u16(0x0608) + u32(0)) + u8(1 + 8 * 2)    # TPDO1 fault statusword node 3
    inj += u8(3) + frame(0, bytes([0x60, 0, 0x10, 0, 0, 0, 0, 0])) + u8(5)  # stray SDO response
    inj += m_steps(20) + m_cmd(5) + m_steps(20)
    write("master", "injected.bin", inj)
    nonfinite = booted + enable + u8(7) + u8(0) + u8(0) + u8(1) + u8(2) + u32(0) + u32(0x7FF00000) + m_steps(5)
    write("master", "nonfinite_setpoint.bin", nonfinite)
    write("master", "nmt.bin", booted + m_cmd(6, 1, 0) + m_steps(20) + m_cmd(7, 3, 2) + m_steps(64) + m_steps(64))


# ---- pose_frames ---------------------------------------------------------------------
def pose_classic(counter, x, y, z, phi, v=(0, 0, 0, 0), acc=None, base=0x1F0):
    flags = 0x01 | (0x02 if acc else 0)
    nm = lambda m: int(round(m * 1e9))
    out = []
    vx = lambda s: int(round(s / 5e-4))
    out.append(frame(base + 0, u8(counter) + struct.pack("<i", nm(x)) + struct.pack("<h", vx(v[0])) + u8(flags)))
    out.append(frame(base + 1, u8(counter) + struct.pack("<i", nm(y)) + struct.pack("<h", vx(v[1])) + u8(0)))
    out.append(frame(base + 2, u8(counter) + struct.pack("<i", nm(z)) + struct.pack("<h", vx(v[2])) + u8(0)))
    out.append(frame(base + 3, u8(counter) + struct.pack("<i", int(round(phi * 1e6))) +
                     struct.pack("<h", int(round(v[3] / 1e-3))) + u8(0)))
    if acc:
        out.append(frame(base + 4, u8(counter) + b"".join(struct.pack("<h", int(round(a / 1e-2))) for a in acc[:3]) +
                         struct.pack("<b", int(round(acc[3] / 10)))))
    return out


def pose_fd(counter, vals, flags=0x03, base=0x1F0):
    body = u16(counter) + u8(flags) + u8(0)
    body += b"".join(struct.pack("<i", v) for v in vals) + bytes(12)
    return frame(base + 5, body, FD | BRS)


def pose_frames():
    take = u8(3)
    steer = lambda frames: b"".join(u8(0) + f + u16(100) for f in frames)  # op 0: frame as given
    classic = u8(0)
    seq = b""
    for k in range(4):
        seq += steer(pose_classic(k, 0.01 * k, 0.0, -0.8, 0.0, (0.1, 0, 0, 0), (1.0, 0, 0, 0) if k % 2 else None)) + take
    write("pose_frames", "classic.bin", classic + seq)
    write("pose_frames", "classic_gaps.bin", classic +
          steer(pose_classic(7, 0, 0, -0.8, 0)[:3]) + take + steer(pose_classic(9, 0, 0, -0.8, 0)) + take +
          steer(pose_classic(9, 0, 0, -0.8, 0)) + take + take)
    nan = [-(1 << 31)] * 12
    write("pose_frames", "fd.bin", u8(1) +
          b"".join(u8(0) + pose_fd(k, [1000 * k, 0, -800000000, 0] + [0] * 8) + u16(50) + take for k in range(3)) +
          u8(0) + pose_fd(3, nan) + u16(9) + take)
    write("pose_frames", "other_base.bin", u8(2) + u16(0x300) +
          b"".join(u8(0) + f + u16(1) for f in pose_classic(1, 0.3, 0.3, -0.5, 1.0, base=0x300)) + take)


def status_request():
    """Byte 0 the peer (0 root, 1 the daemon's user, 2 its group as primary group, 3 its
    group as a supplementary one, 4 a stranger), byte 1 statistics attached (bit 0), then
    the request as a client writes it."""
    reqs = {
        "status": b"status\n", "status_json": b"status json\n", "empty": b"\n",
        "start": b"start\n", "stop": b"stop\r\n", "reset": b"reset   \n",
        "payload": b"payload 0.5\n", "payload_bad": b"payload 1e999\n", "payload_neg": b"payload -1\n",
        "payload_none": b"payload\n", "unknown": b"move 1 2 3\n", "two_lines": b"status\nstart\n",
        "payload_no_blank": b"payload99\n",  # once read as 9 kg
        "payload_hex": b"payload 0x10\n", "payload_hexfloat": b"payload 0x1p4\n",  # once read as 16 kg
        "payload_nul": b"payload 5\x00junk\n",  # once read as 5 kg
    }
    for i, (name, r) in enumerate(sorted(reqs.items())):
        write("status_request", name + ".bin", u8(i % 5) + u8(i % 2) + r)
    write("status_request", "stranger_start.bin", u8(4) + u8(0) + b"start\n")
    write("status_request", "stranger_payload.bin", u8(4) + u8(1) + b"payload 2\n")
    write("status_request", "supplementary_payload.bin", u8(3) + u8(1) + b"payload 2\n")


# ---- eds -------------------------------------------------------------------------------
def eds():
    """Data sheets in the styles the reader takes (the start of the shipped and the test
    files, CRLF, CompactSubObj, $NODEID expressions) and a few it refuses."""
    for name, path in (("sim_head.eds", ROOT / "config" / "eds" / "delta-sim-drive.eds"),
                       ("acme_head.eds", ROOT / "tests" / "canopen" / "eds" / "acme-x402.eds"),
                       ("tiny_head.eds", ROOT / "tests" / "canopen" / "eds" / "tiny-ts8.eds")):
        write("eds", name, path.read_bytes()[:4000])
    var = "[6040]\nParameterName=Controlword\nObjectType=0x7\nDataType=0x0006\nAccessType=rww\nPDOMapping=1\n"
    write("eds", "var.eds", "[DeviceInfo]\nVendorNumber=0x10\nProductNumber=2\n" + var)
    write("eds", "crlf.eds", ("; comment\n[DeviceInfo]\nVendorNumber = 0x10\n" + var).replace("\n", "\r\n"))
    write("eds", "compact.eds",
          "[1016]\nParameterName=hb\nObjectType=0x8\nDataType=0x0007\nAccessType=rw\nCompactSubObj=3\n"
          "DefaultValue=0\nHighLimit=0x7FFFFF\n[1016Name]\nNrOfEntries=1\n1=master\n[1016Value]\n2=$NODEID+5\n")
    write("eds", "record.eds",
          "[OptionalObjects]\nSupportedObjects=1\n1=0x1800\n[1800]\nParameterName=tpdo1\nObjectType=0x9\nSubNumber=2\n"
          "[1800sub0]\nParameterName=n\nDataType=5\nAccessType=const\nDefaultValue=1\n"
          "[1800sub1]\nParameterName=cob\nDataType=7\nAccessType=rw\nDefaultValue=0x180+$NODEID\n"
          "LowLimit=0x181\nHighLimit=0x1FF\n")
    write("eds", "limits.eds", "[6007]\nParameterName=a\nDataType=3\nAccessType=rw\nLowLimit=-1\nHighLimit=3\nDefaultValue=-1\n"
          "[60C0]\nParameterName=b\nDataType=2\nAccessType=rw\nLowLimit=-128\nHighLimit=0x7F\nDefaultValue=010\n")
    write("eds", "bad_limits.eds", "[6007]\nParameterName=a\nDataType=3\nAccessType=rw\nLowLimit=5\nHighLimit=3\n")
    write("eds", "bad_line.eds", "[6040]\nParameterName=cw\nnot a key\n")


def main():
    if OUT.exists():
        shutil.rmtree(OUT)
    for gen in (config_yaml, trajectory_csv, canopen_codecs, pdo, sdo_client, sim_drive, master, pose_frames,
                status_request, eds):
        gen()
    n = sum(1 for _ in OUT.rglob("*") if _.is_file())
    print("make_corpus: %d seeds in %s" % (n, OUT.relative_to(ROOT)))


if __name__ == "__main__":
    main()
