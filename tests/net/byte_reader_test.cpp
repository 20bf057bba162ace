// net::ByteReader: both byte orders at every width, bounds, the sticky failure, views.
#include "net/byte_reader.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <limits>
#include <type_traits>

namespace mh::net {
namespace {

constexpr std::array<std::uint8_t, 8> kCounting = {0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08};

// A plain cursor over a borrowed buffer: nothing owned, nothing to allocate.
static_assert(std::is_trivially_copyable_v<ByteReader>);
static_assert(std::is_trivially_destructible_v<ByteReader>);

TEST(ByteReader, ReadsEveryWidthLittleEndian) {
  ByteReader r(kCounting);
  std::uint8_t a = 0;
  std::uint16_t b = 0;
  std::uint32_t c = 0;
  ASSERT_TRUE(r.le(a, b));
  ASSERT_TRUE(r.le(c));
  EXPECT_EQ(a, 0x01);
  EXPECT_EQ(b, 0x0302);
  EXPECT_EQ(c, 0x07060504u);
  EXPECT_EQ(r.offset(), 7u);
  ByteReader r64(kCounting);
  std::uint64_t d = 0;
  ASSERT_TRUE(r64.le(d));
  EXPECT_EQ(d, 0x0807060504030201ull);
  EXPECT_EQ(r64.remaining(), 0u);
}

TEST(ByteReader, ReadsEveryWidthBigEndian) {
  ByteReader r(kCounting);
  std::uint8_t a = 0;
  std::uint16_t b = 0;
  std::uint32_t c = 0;
  ASSERT_TRUE(r.be(a, b, c));
  EXPECT_EQ(a, 0x01);
  EXPECT_EQ(b, 0x0203);
  EXPECT_EQ(c, 0x04050607u);
  ByteReader r64(kCounting);
  std::uint64_t d = 0;
  ASSERT_TRUE(r64.be(d));
  EXPECT_EQ(d, 0x0102030405060708ull);
}

TEST(ByteReader, SignedIntegersKeepTheirSign) {
  constexpr std::array<std::uint8_t, 6> bytes = {0xfe, 0xff, 0xff, 0xff, 0xff, 0xfd};
  ByteReader r(bytes);
  std::int32_t le = 0;
  std::int16_t be = 0;
  ASSERT_TRUE(r.le(le));
  ASSERT_TRUE(r.be(be));
  EXPECT_EQ(le, -2);
  EXPECT_EQ(be, -3);
}

TEST(ByteReader, FloatsAreIeeeBitPatternsInEitherOrder) {
  // 1.0f = 0x3f800000, -2.0 = 0xc000000000000000.
  constexpr std::array<std::uint8_t, 16> bytes = {0x00, 0x00, 0x80, 0x3f, 0x3f, 0x80, 0x00, 0x00,
                                                  0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xc0};
  ByteReader r(bytes);
  float le = 0, be = 0;
  double d = 0;
  ASSERT_TRUE(r.le(le));
  ASSERT_TRUE(r.be(be));
  ASSERT_TRUE(r.le(d));
  EXPECT_EQ(le, 1.0f);
  EXPECT_EQ(be, 1.0f);
  EXPECT_EQ(d, -2.0);
}

TEST(ByteReader, AShortReadFailsWithoutMovingOrWriting) {
  ByteReader r(kCounting.data(), 3);
  std::uint32_t v = 0xdeadbeef;
  EXPECT_FALSE(r.le(v));
  EXPECT_TRUE(r.failed());
  EXPECT_EQ(v, 0xdeadbeefu);
  EXPECT_EQ(r.offset(), 0u);
  EXPECT_EQ(r.remaining(), 3u);
}

TEST(ByteReader, TheFirstFailureSticks) {
  ByteReader r(kCounting.data(), 3);
  std::uint32_t big = 0;
  std::uint8_t small = 0;
  ASSERT_FALSE(r.be(big));
  // One byte would fit, but the reader has failed: every later read fails too.
  EXPECT_FALSE(r.u8(small));
  EXPECT_FALSE(r.skip(0));
  EXPECT_FALSE(r.seek(0));
  EXPECT_EQ(small, 0);
}

TEST(ByteReader, ASeriesStoresTheValuesBeforeTheFailingOne) {
  ByteReader r(kCounting.data(), 5);
  std::uint16_t a = 0, b = 0, c = 0;
  EXPECT_FALSE(r.be(a, b, c));
  EXPECT_EQ(a, 0x0102);
  EXPECT_EQ(b, 0x0304);
  EXPECT_EQ(c, 0);
  EXPECT_EQ(r.offset(), 4u);
}

TEST(ByteReader, FailFromTheDecoderStopsLaterReads) {
  ByteReader r(kCounting);
  EXPECT_FALSE(r.fail());
  std::uint8_t v = 0;
  EXPECT_FALSE(r.u8(v));
  EXPECT_TRUE(r.failed());
}

TEST(ByteReader, NeedSkipAndSeekStayInsideTheBuffer) {
  ByteReader r(kCounting);
  EXPECT_TRUE(r.need(8));
  EXPECT_TRUE(r.skip(6));
  EXPECT_EQ(r.remaining(), 2u);
  EXPECT_TRUE(r.seek(1));  // back
  EXPECT_EQ(r.offset(), 1u);
  EXPECT_TRUE(r.seek(8));  // the end itself is a valid position
  EXPECT_EQ(r.remaining(), 0u);
  EXPECT_FALSE(r.seek(9));
  EXPECT_TRUE(r.failed());
  EXPECT_EQ(r.offset(), 8u);

  ByteReader s(kCounting);
  EXPECT_FALSE(s.need(9));
  EXPECT_TRUE(s.failed());
  ByteReader k(kCounting);
  EXPECT_FALSE(k.skip(std::numeric_limits<std::size_t>::max()));
  EXPECT_EQ(k.offset(), 0u);
}

TEST(ByteReader, BytesViewIntoTheCallersBuffer) {
  ByteReader r(kCounting);
  std::span<const std::uint8_t> v;
  ASSERT_TRUE(r.skip(2));
  ASSERT_TRUE(r.bytes(3, v));
  EXPECT_EQ(v.data(), kCounting.data() + 2);
  EXPECT_EQ(v.size(), 3u);
  EXPECT_EQ(r.offset(), 5u);
  EXPECT_FALSE(r.bytes(4, v));
  EXPECT_EQ(v.data(), kCounting.data() + 2);  // untouched on failure
}

TEST(ByteReader, CstrEndsAtTheNulAndMovesPastIt) {
  constexpr std::array<std::uint8_t, 7> bytes = {'a', 'b', 0, 0, 'c', 'd', 'e'};
  ByteReader r(bytes);
  std::string_view s;
  ASSERT_TRUE(r.cstr(s));
  EXPECT_EQ(s, "ab");
  EXPECT_EQ(static_cast<const void*>(s.data()), static_cast<const void*>(bytes.data()));
  ASSERT_TRUE(r.cstr(s));
  EXPECT_EQ(s, "");
  EXPECT_EQ(r.offset(), 4u);
  // "cde" has no terminator inside the buffer.
  EXPECT_FALSE(r.cstr(s));
  EXPECT_TRUE(r.failed());
  EXPECT_EQ(r.offset(), 4u);
}

TEST(ByteReader, AnEmptyBufferFailsEveryRead) {
  ByteReader r(nullptr, 0);
  std::string_view s;
  EXPECT_TRUE(r.need(0));
  EXPECT_FALSE(r.cstr(s));
  ByteReader r2(std::span<const std::uint8_t>{});
  std::uint8_t v = 0;
  EXPECT_FALSE(r2.u8(v));
  EXPECT_TRUE(r2.failed());
}

}  // namespace
}  // namespace mh::net
