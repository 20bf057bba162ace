// ByteReader: the bounds-checked cursor every binary protocol decoder reads with.
//
// It reads fixed-size little- or big-endian integers and IEEE floats, raw byte runs and
// NUL-terminated strings from a caller-owned buffer. The first failure sticks: a read past
// the end fails, does not move the cursor, and every later read fails too, so a decoder can
// read a run of fields and check once. Decoders with their own error codes wrap it and
// record why they failed (fail()); the reader only knows that it has.
//
// Never allocates and never throws; views it hands out (bytes(), cstr()) point into the
// caller's buffer and live as long as it does. Thread-safety: a plain value, one thread.
#pragma once

#include <bit>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>
#include <type_traits>

namespace mh::net {

class ByteReader {
  template <class T>
  static constexpr bool kReadable = (std::integral<T> && !std::same_as<T, bool>) || std::floating_point<T>;

 public:
  ByteReader(const std::uint8_t* data, std::size_t size) : p_(data), n_(size) {}
  explicit ByteReader(std::span<const std::uint8_t> s) : ByteReader(s.data(), s.size()) {}

  bool failed() const { return failed_; }
  std::size_t size() const { return n_; }
  std::size_t offset() const { return off_; }
  std::size_t remaining() const { return n_ - off_; }
  // Marks the reader failed (a decoder's own check, such as a bad count); returns false.
  bool fail() {
    failed_ = true;
    return false;
  }

  // True when `k` more bytes can be read; else the reader fails.
  bool need(std::size_t k) {
    if (failed_) return false;
    if (remaining() < k) return fail();
    return true;
  }
  bool skip(std::size_t k) {
    if (!need(k)) return false;
    off_ += k;
    return true;
  }
  // Moves to absolute offset `pos` (forwards or back) within the buffer.
  bool seek(std::size_t pos) {
    if (failed_) return false;
    if (pos > n_) return fail();
    off_ = pos;
    return true;
  }

  bool u8(std::uint8_t& v) {
    if (!need(1)) return false;
    v = p_[off_++];
    return true;
  }
  // Fixed-width integers and floats, in order; the width is each type's (std::uint16_t reads
  // 2 bytes). True when all were read; values before a failing one are stored.
  template <class... T>
    requires(sizeof...(T) > 0 && (kReadable<T> && ...))
  bool le(T&... v) {
    return (read<T, false>(v) && ...);
  }
  template <class... T>
    requires(sizeof...(T) > 0 && (kReadable<T> && ...))
  bool be(T&... v) {
    return (read<T, true>(v) && ...);
  }

  // The next `k` bytes as a view into the buffer.
  bool bytes(std::size_t k, std::span<const std::uint8_t>& out) {
    if (!need(k)) return false;
    out = std::span<const std::uint8_t>(p_ + off_, k);
    off_ += k;
    return true;
  }
  // A NUL-terminated string (the view excludes the NUL, the cursor moves past it). Fails
  // when no NUL is left in the buffer.
  bool cstr(std::string_view& out) {
    if (failed_) return false;
    const void* end = remaining() ? std::memchr(p_ + off_, 0, remaining()) : nullptr;
    if (!end) return fail();
    const auto len = static_cast<std::size_t>(static_cast<const std::uint8_t*>(end) - (p_ + off_));
    out = std::string_view(reinterpret_cast<const char*>(p_ + off_), len);
    off_ += len + 1;
    return true;
  }

 private:
  template <class T, bool kBig>
  bool read(T& v) {
    constexpr std::size_t k = sizeof(T);
    static_assert(k == 1 || k == 2 || k == 4 || k == 8);
    using U = std::conditional_t<k == 1, std::uint8_t,
                                 std::conditional_t<k == 2, std::uint16_t,
                                                    std::conditional_t<k == 4, std::uint32_t, std::uint64_t>>>;
    if (!need(k)) return false;
    U u = 0;
    for (std::size_t i = 0; i < k; ++i) {
      const std::size_t shift = 8 * (kBig ? k - 1 - i : i);
      u = static_cast<U>(u | (static_cast<U>(p_[off_ + i]) << shift));
    }
    off_ += k;
    v = std::bit_cast<T>(u);
    return true;
  }

  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t off_ = 0;
  bool failed_ = false;
};

}  // namespace mh::net
