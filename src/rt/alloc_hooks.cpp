// Allocation hooks: replaces the global allocation functions of the program it is
// linked into and counts every heap operation (delta::rt::detail::note_alloc/free)
// before forwarding to glibc's own malloc (__libc_malloc and friends). Built as an
// object library so that it is linked whole; link it only into executables.
// Compiled with -fno-builtin so the compiler does not turn the forwarding into calls
// of the functions being defined here.
#include <cerrno>
#include <cstddef>
#include <new>

#include "delta/rt/alloc_guard.hpp"

extern "C" {
void* __libc_malloc(std::size_t) noexcept;
void* __libc_calloc(std::size_t, std::size_t) noexcept;
void* __libc_realloc(void*, std::size_t) noexcept;
void __libc_free(void*) noexcept;
void* __libc_memalign(std::size_t, std::size_t) noexcept;
void* __libc_valloc(std::size_t) noexcept;
void* __libc_pvalloc(std::size_t) noexcept;

extern const int delta_rt_alloc_hooks_present;
const int delta_rt_alloc_hooks_present = 1;
}

namespace {

using delta::rt::detail::note_alloc;
using delta::rt::detail::note_free;

void* new_impl(std::size_t n) {
  note_alloc(n);
  for (;;) {
    if (void* p = __libc_malloc(n != 0 ? n : 1)) return p;
    std::new_handler h = std::get_new_handler();
    if (h == nullptr) throw std::bad_alloc();
    h();
  }
}

void* new_aligned_impl(std::size_t n, std::align_val_t al) {
  note_alloc(n);
  auto a = static_cast<std::size_t>(al);
  if (a < sizeof(void*)) a = sizeof(void*);
  for (;;) {
    if (void* p = __libc_memalign(a, n != 0 ? n : 1)) return p;
    std::new_handler h = std::get_new_handler();
    if (h == nullptr) throw std::bad_alloc();
    h();
  }
}

void delete_impl(void* p) noexcept {
  if (p == nullptr) return;
  note_free();
  __libc_free(p);
}

}  // namespace

extern "C" {

void* malloc(std::size_t n) noexcept {
  note_alloc(n);
  return __libc_malloc(n);
}

void* calloc(std::size_t n, std::size_t size) noexcept {
  note_alloc(n * size);
  return __libc_calloc(n, size);
}

void* realloc(void* p, std::size_t n) noexcept {
  note_alloc(n);
  return __libc_realloc(p, n);
}

void free(void* p) noexcept { delete_impl(p); }

void* memalign(std::size_t alignment, std::size_t n) noexcept {
  note_alloc(n);
  return __libc_memalign(alignment, n);
}

void* aligned_alloc(std::size_t alignment, std::size_t n) noexcept {
  note_alloc(n);
  return __libc_memalign(alignment, n);
}

int posix_memalign(void** out, std::size_t alignment, std::size_t n) noexcept {
  if (alignment < sizeof(void*) || (alignment & (alignment - 1)) != 0) return EINVAL;
  note_alloc(n);
  void* p = __libc_memalign(alignment, n);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}

void* valloc(std::size_t n) noexcept {
  note_alloc(n);
  return __libc_valloc(n);
}

void* pvalloc(std::size_t n) noexcept {
  note_alloc(n);
  return __libc_pvalloc(n);
}

}  // extern "C"

void* operator new(std::size_t n) { return new_impl(n); }
void* operator new[](std::size_t n) { return new_impl(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return new_impl(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return new_impl(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t n, std::align_val_t a) { return new_aligned_impl(n, a); }
void* operator new[](std::size_t n, std::align_val_t a) { return new_aligned_impl(n, a); }
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  try {
    return new_aligned_impl(n, a);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  try {
    return new_aligned_impl(n, a);
  } catch (...) {
    return nullptr;
  }
}

void operator delete(void* p) noexcept { delete_impl(p); }
void operator delete[](void* p) noexcept { delete_impl(p); }
void operator delete(void* p, std::size_t) noexcept { delete_impl(p); }
void operator delete[](void* p, std::size_t) noexcept { delete_impl(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { delete_impl(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { delete_impl(p); }
void operator delete(void* p, std::align_val_t) noexcept { delete_impl(p); }
void operator delete[](void* p, std::align_val_t) noexcept { delete_impl(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { delete_impl(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { delete_impl(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { delete_impl(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { delete_impl(p); }
