// SocketCAN raw-socket transport (see delta/io/socketcan.hpp).
#include "delta/io/socketcan.hpp"

#include <fcntl.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if_arp.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "delta/io/loopback.hpp"  // valid_frame, monotonic_ns

namespace delta::io {

static_assert(kEffFlag == CAN_EFF_FLAG && kRtrFlag == CAN_RTR_FLAG && kErrFlag == CAN_ERR_FLAG);
static_assert(kSffMask == CAN_SFF_MASK && kEffMask == CAN_EFF_MASK);
static_assert(can_err::kClassMask == CAN_ERR_MASK);

bool to_kernel(const CanFrame& in, canfd_frame& out, bool& fd_out) noexcept {
  if (!valid_frame(in) || in.error()) return false;
  std::memset(&out, 0, sizeof out);
  canid_t id = (in.flags & CanFrame::kExt) ? ((in.id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (in.id & CAN_SFF_MASK);
  if (in.flags & CanFrame::kRtr) id |= CAN_RTR_FLAG;
  out.can_id = id;
  out.len = in.len;
  fd_out = in.fd();
  if (fd_out && (in.flags & CanFrame::kBrs)) out.flags = CANFD_BRS;
  // A remote frame carries a length code but no data.
  if (!(in.flags & CanFrame::kRtr)) std::memcpy(out.data, in.data.data(), in.len);
  return true;
}

bool from_kernel(const canfd_frame& in, std::size_t nbytes, CanFrame& out) noexcept {
  out = CanFrame{};
  const bool fd = nbytes == CANFD_MTU;
  if (!fd && nbytes != CAN_MTU) return false;
  if (in.len > (fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN)) return false;
  if (in.can_id & CAN_ERR_FLAG) {
    out.id = in.can_id & CAN_ERR_MASK;
    out.flags = CanFrame::kErr;
  } else if (in.can_id & CAN_EFF_FLAG) {
    out.id = in.can_id & CAN_EFF_MASK;
    out.flags = CanFrame::kExt;
  } else {
    out.id = in.can_id & CAN_SFF_MASK;
  }
  if (in.can_id & CAN_RTR_FLAG) out.flags |= CanFrame::kRtr;
  if (fd) {
    out.flags |= CanFrame::kFd;
    if (in.flags & CANFD_BRS) out.flags |= CanFrame::kBrs;
  }
  out.len = in.len;
  std::memcpy(out.data.data(), in.data, in.len);
  return true;
}

// Receive buffers for one recvmmsg batch, allocated once in open().
struct SocketCanTransport::Batch {
  static constexpr std::size_t kCtl = CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t)) + 64;
  std::array<canfd_frame, kBatch> frames{};
  std::array<iovec, kBatch> iov{};
  std::array<mmsghdr, kBatch> msgs{};
  std::array<std::array<unsigned char, kCtl>, kBatch> ctl{};
};

namespace {

std::string errno_text(int e) {
  return std::string(std::strerror(e)) + " (errno " + std::to_string(e) + ")";
}

bool set_opt(int fd, int level, int name, const void* v, socklen_t len, const char* what,
             const std::string& ifname, std::string& error) {
  if (setsockopt(fd, level, name, v, len) == 0) return true;
  error = "CAN interface '" + ifname + "': setting " + what + " failed: " + errno_text(errno);
  return false;
}

}  // namespace

SocketCanTransport::SocketCanTransport(int fd, SocketCanOptions options)
    : fd_(fd), options_(std::move(options)), batch_(std::make_unique<Batch>()) {
  filters_.assign(options_.filters);
  for (std::size_t i = 0; i < kBatch; ++i) {
    batch_->iov[i].iov_base = &batch_->frames[i];
    batch_->iov[i].iov_len = sizeof(canfd_frame);
  }
}

SocketCanTransport::~SocketCanTransport() {
  if (fd_ >= 0) ::close(fd_);
}

std::unique_ptr<SocketCanTransport> SocketCanTransport::open(const SocketCanOptions& o, std::string& error) {
  error.clear();
  const std::string& name = o.interface;
  if (name.empty() || name.size() >= IFNAMSIZ) {
    error = "CAN interface name '" + name + "' is empty or longer than " + std::to_string(IFNAMSIZ - 1) + " characters";
    return nullptr;
  }
  if (o.filters.size() > FilterSet::kMax) {
    error = "CAN interface '" + name + "': " + std::to_string(o.filters.size()) + " receive filters, at most " +
            std::to_string(FilterSet::kMax) + " supported";
    return nullptr;
  }
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    const int e = errno;
    if (e == EAFNOSUPPORT) {
      error = "cannot open a CAN socket for '" + name + "': the kernel has no CAN support (" + errno_text(e) +
              "); load the modules (modprobe can-raw; modprobe vcan for a virtual bus) or use a kernel "
              "built with CONFIG_CAN";
    } else if (e == EPROTONOSUPPORT) {
      error = "cannot open a CAN socket for '" + name + "': raw CAN protocol missing (" + errno_text(e) +
              "); modprobe can-raw";
    } else {
      error = "cannot open a CAN socket for '" + name + "': " + errno_text(e);
    }
    return nullptr;
  }
  auto fail = [&](std::string msg) {
    ::close(fd);
    error = std::move(msg);
    return nullptr;
  };

  ifreq ifr{};
  std::memcpy(ifr.ifr_name, name.c_str(), name.size() + 1);
  if (ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
    const int e = errno;
    if (e == ENODEV)
      return fail("CAN interface '" + name + "' not found (for a virtual bus: ip link add dev " + name +
                  " type vcan && ip link set " + name + " up)");
    return fail("CAN interface '" + name + "': looking it up failed: " + errno_text(e));
  }
  const int ifindex = ifr.ifr_ifindex;
  if (ioctl(fd, SIOCGIFHWADDR, &ifr) == 0 && ifr.ifr_hwaddr.sa_family != ARPHRD_CAN)
    return fail("interface '" + name + "' is not a CAN interface (hardware type " +
                std::to_string(ifr.ifr_hwaddr.sa_family) + ")");
  if (ioctl(fd, SIOCGIFFLAGS, &ifr) == 0 && !(ifr.ifr_flags & IFF_UP))
    return fail("CAN interface '" + name + "' is down (ip link set " + name + " up)");
  if (o.fd) {
    if (ioctl(fd, SIOCGIFMTU, &ifr) == 0 && ifr.ifr_mtu != static_cast<int>(CANFD_MTU))
      return fail("CAN interface '" + name + "' is not in CAN FD mode (MTU " + std::to_string(ifr.ifr_mtu) +
                  ", needs " + std::to_string(CANFD_MTU) + ": ip link set " + name + " mtu 72)");
    const int on = 1;
    if (!set_opt(fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on, "CAN_RAW_FD_FRAMES", name, error)) {
      ::close(fd);
      return nullptr;
    }
  }

  std::string err;
  bool ok = true;
  if (o.kernel_filters) {
    std::vector<can_filter> kf;
    kf.reserve(o.filters.size());
    for (const CanFilter& f : o.filters) kf.push_back({f.invert ? (f.id | CAN_INV_FILTER) : f.id, f.mask});
    // An empty list is legal: the socket then receives no data frames at all.
    ok = set_opt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, kf.empty() ? nullptr : kf.data(),
                 static_cast<socklen_t>(kf.size() * sizeof(can_filter)), "CAN_RAW_FILTER", name, err);
  }
  const can_err_mask_t em = o.error_mask & CAN_ERR_MASK;
  ok = ok && set_opt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &em, sizeof em, "CAN_RAW_ERR_FILTER", name, err);
  const int loop = o.loopback ? 1 : 0;
  ok = ok && set_opt(fd, SOL_CAN_RAW, CAN_RAW_LOOPBACK, &loop, sizeof loop, "CAN_RAW_LOOPBACK", name, err);
  const int own = o.receive_own ? 1 : 0;
  ok = ok && set_opt(fd, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &own, sizeof own, "CAN_RAW_RECV_OWN_MSGS", name, err);
  const int on = 1;
  ok = ok && set_opt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on, "SO_TIMESTAMPNS", name, err);
  ok = ok && set_opt(fd, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on, "SO_RXQ_OVFL", name, err);
  if (ok && o.send_buffer_bytes > 0)
    ok = set_opt(fd, SOL_SOCKET, SO_SNDBUF, &o.send_buffer_bytes, sizeof(int), "SO_SNDBUF", name, err);
  if (ok && o.receive_buffer_bytes > 0)
    ok = set_opt(fd, SOL_SOCKET, SO_RCVBUF, &o.receive_buffer_bytes, sizeof(int), "SO_RCVBUF", name, err);
  if (!ok) return fail(err);

  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifindex;
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) < 0)
    return fail("CAN interface '" + name + "': bind failed: " + errno_text(errno));

  return std::unique_ptr<SocketCanTransport>(new SocketCanTransport(fd, o));
}

SendResult SocketCanTransport::send(const CanFrame& f) noexcept {
  canfd_frame k;
  bool fd = false;
  if (!to_kernel(f, k, fd) || (fd && !options_.fd)) {
    ++stats_.tx_errors;
    last_errno_ = EINVAL;
    return SendResult::Error;
  }
  const std::size_t n = fd ? CANFD_MTU : CAN_MTU;
  for (;;) {
    const ssize_t r = ::send(fd_, &k, n, MSG_DONTWAIT);
    if (r == static_cast<ssize_t>(n)) {
      ++stats_.tx_frames;
      return SendResult::Ok;
    }
    const int e = r < 0 ? errno : EIO;
    if (e == EINTR) continue;
    last_errno_ = e;
    if (e == ENOBUFS || e == EAGAIN || e == EWOULDBLOCK) {
      ++stats_.tx_dropped;
      return SendResult::QueueFull;
    }
    ++stats_.tx_errors;
    return SendResult::Error;
  }
}

std::size_t SocketCanTransport::receive(CanFrame* out, std::size_t max) noexcept {
  Batch& b = *batch_;
  std::size_t taken = 0;
  std::int64_t rt_minus_mono = 0;
  if (options_.clock == TimestampClock::Monotonic) {
    timespec rt{};
    clock_gettime(CLOCK_REALTIME, &rt);
    const std::uint64_t mono = monotonic_ns();
    rt_minus_mono = static_cast<std::int64_t>(rt.tv_sec) * 1000000000LL + rt.tv_nsec - static_cast<std::int64_t>(mono);
  }
  while (taken < max) {
    const std::size_t want = (max - taken) < kBatch ? (max - taken) : kBatch;
    for (std::size_t i = 0; i < want; ++i) {
      msghdr& h = b.msgs[i].msg_hdr;
      h = msghdr{};
      h.msg_iov = &b.iov[i];
      h.msg_iovlen = 1;
      h.msg_control = b.ctl[i].data();
      h.msg_controllen = b.ctl[i].size();
      b.msgs[i].msg_len = 0;
    }
    const int got = ::recvmmsg(fd_, b.msgs.data(), static_cast<unsigned>(want), MSG_DONTWAIT, nullptr);
    if (got < 0) {
      const int e = errno;
      if (e == EINTR) continue;
      if (e != EAGAIN && e != EWOULDBLOCK) {
        last_errno_ = e;
        ++stats_.rx_errors;
      }
      break;
    }
    for (int i = 0; i < got; ++i) {
      const std::size_t ui = static_cast<std::size_t>(i);
      msghdr& h = b.msgs[ui].msg_hdr;
      std::uint64_t stamp = 0;
      for (cmsghdr* c = CMSG_FIRSTHDR(&h); c != nullptr; c = CMSG_NXTHDR(&h, c)) {
        if (c->cmsg_level != SOL_SOCKET) continue;
        if (c->cmsg_type == SCM_TIMESTAMPNS) {
          timespec ts;
          std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
          const std::int64_t real = static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
          stamp = static_cast<std::uint64_t>(real - rt_minus_mono);
        } else if (c->cmsg_type == SO_RXQ_OVFL) {
          std::uint32_t drops;
          std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
          // Cumulative count of frames the kernel dropped on this socket's queue.
          stats_.rx_overflow += static_cast<std::uint32_t>(drops - last_drop_count_);
          last_drop_count_ = drops;
        }
      }
      CanFrame& f = out[taken];
      if ((h.msg_flags & MSG_TRUNC) || !from_kernel(b.frames[ui], b.msgs[ui].msg_len, f)) {
        ++stats_.rx_errors;
        continue;
      }
      f.timestamp_ns = stamp;
      if (f.error()) {
        decode_error_frame(f, last_error_);
        count_error(last_error_, stats_);
        if (last_error_.state != BusState::Unknown) bus_state_ = last_error_.state;
      } else if (!filters_.accepts(f)) {
        ++stats_.rx_filtered;
        continue;
      }
      ++stats_.rx_frames;
      ++taken;
    }
    if (static_cast<std::size_t>(got) < want) break;
  }
  return taken;
}

bool SocketCanTransport::wait_readable(std::int64_t timeout_ns) noexcept {
  const std::uint64_t start = monotonic_ns();
  for (;;) {
    pollfd p{fd_, POLLIN, 0};
    timespec ts{};
    timespec* tsp = nullptr;
    if (timeout_ns >= 0) {
      const std::uint64_t el = monotonic_ns() - start;
      const std::uint64_t left = el >= static_cast<std::uint64_t>(timeout_ns) ? 0 : static_cast<std::uint64_t>(timeout_ns) - el;
      ts.tv_sec = static_cast<time_t>(left / 1000000000ULL);
      ts.tv_nsec = static_cast<long>(left % 1000000000ULL);
      tsp = &ts;
    }
    const int r = ::ppoll(&p, 1, tsp, nullptr);
    if (r > 0) return (p.revents & (POLLIN | POLLERR)) != 0;
    if (r == 0) return false;
    if (errno != EINTR) {
      last_errno_ = errno;
      return false;
    }
  }
}

}  // namespace delta::io
