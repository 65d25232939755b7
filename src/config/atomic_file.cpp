#include "delta/config/atomic_file.hpp"

#include <cerrno>
#include <cstdlib>
#include <sys/stat.h>
#include <unistd.h>

#include <vector>

namespace delta::config {

AtomicFile::~AtomicFile() { discard(); }

bool AtomicFile::open(const std::string& path) {
  discard();
  path_ = path;
  std::string pattern = path + ".tmp-XXXXXX";
  std::vector<char> buf(pattern.begin(), pattern.end());
  buf.push_back('\0');
  const int fd = ::mkstemp(buf.data());
  if (fd < 0) return false;
  tmp_.assign(buf.data());
  // mkstemp creates 0600; give the result the permissions a plain fopen would.
  const mode_t mask = ::umask(0);
  ::umask(mask);
  (void)::fchmod(fd, 0666 & ~mask);
  f_ = ::fdopen(fd, "w");
  if (f_ == nullptr) {
    const int e = errno;
    ::close(fd);
    ::unlink(tmp_.c_str());
    tmp_.clear();
    errno = e;
    return false;
  }
  return true;
}

bool AtomicFile::commit() {
  if (f_ == nullptr) {
    errno = EBADF;
    return false;
  }
  bool ok = std::fflush(f_) == 0 && !std::ferror(f_);
  int e = errno;
  if (ok && ::fsync(::fileno(f_)) != 0) {
    ok = false;
    e = errno;
  }
  if (std::fclose(f_) != 0 && ok) {
    ok = false;
    e = errno;
  }
  f_ = nullptr;
  if (ok && ::rename(tmp_.c_str(), path_.c_str()) != 0) {
    ok = false;
    e = errno;
  }
  if (!ok) {
    ::unlink(tmp_.c_str());
    tmp_.clear();
    errno = e;
    return false;
  }
  tmp_.clear();
  return true;
}

void AtomicFile::discard() {
  if (f_ != nullptr) {
    std::fclose(f_);
    f_ = nullptr;
  }
  if (!tmp_.empty()) {
    ::unlink(tmp_.c_str());
    tmp_.clear();
  }
}

}  // namespace delta::config
