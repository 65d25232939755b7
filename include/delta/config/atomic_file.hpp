#pragma once
// Writes a file all-or-nothing: the data go to a temporary file in the same directory
// (PATH.tmp-XXXXXX), which commit() renames onto PATH. If commit() is not reached
// (an error, an exception), the destructor removes the temporary file, so no partial
// PATH is ever left behind and an existing PATH stays untouched.
#include <cstdio>
#include <string>

namespace delta::config {

class AtomicFile {
 public:
  AtomicFile() = default;
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  /// Creates the temporary file. Returns false with errno set on failure.
  bool open(const std::string& path);
  /// The stream to write to (valid after a successful open()).
  std::FILE* stream() const { return f_; }
  /// Flushes, syncs, closes and renames onto the target path. Returns false with errno
  /// set on any failure (the temporary file is then removed).
  bool commit();
  /// Removes the temporary file without touching the target.
  void discard();
  const std::string& temp_path() const { return tmp_; }

 private:
  std::FILE* f_ = nullptr;
  std::string path_, tmp_;
};

}  // namespace delta::config
