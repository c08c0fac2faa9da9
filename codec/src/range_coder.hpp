// A binary adaptive range coder (the carry-propagating kind LZMA uses) and the integer models the
// .lod records are written with. Every record field is binarized (flags, unary bucket indices,
// mantissa bits) and each binary decision has its own adaptive probability, so the coder learns the
// statistics of one chunk as it goes; a chunk starts from fresh models, which is what makes chunks
// independently decodable.
//
// The decoder never reads outside its span: past the end it behaves as if it read zero bytes and
// sets overrun(), which the caller turns into an error naming the chunk and record.
#pragma once
#include <cstdint>
#include <span>
#include <vector>

namespace lodglobe::rc {

constexpr int kProbBits = 12;
constexpr uint32_t kProbOne = 1u << kProbBits;
constexpr int kAdaptShift = 5;  // adaptation speed: ~1/32 of the way per observation
constexpr uint32_t kTop = 1u << 24;

struct Bit {
  uint16_t p = kProbOne / 2;  // probability of a 0, in 1/4096
};

class Encoder {
 public:
  void bit(Bit& m, int b) {
    const uint32_t bound = (range_ >> kProbBits) * m.p;
    if (b == 0) {
      range_ = bound;
      m.p = uint16_t(m.p + ((kProbOne - m.p) >> kAdaptShift));
    } else {
      low_ += bound;
      range_ -= bound;
      m.p = uint16_t(m.p - (m.p >> kAdaptShift));
    }
    normalize();
  }
  // `count` equiprobable bits, most significant first (count <= 24 per call).
  void raw(uint32_t value, int count) {
    while (count > 0) {
      const int c = count > 16 ? 16 : count;
      count -= c;
      const uint32_t part = (value >> count) & ((1u << c) - 1);
      range_ >>= c;
      low_ += uint64_t(part) * range_;
      while (range_ < kTop) {
        range_ <<= 8;
        shift_low();
      }
    }
  }
  std::vector<uint8_t> finish() {
    for (int i = 0; i < 5; ++i) shift_low();
    // The first byte shifted out is always the initial zero cache; drop it.
    out_.erase(out_.begin());
    return std::move(out_);
  }
  size_t bytes_so_far() const { return out_.size() + cache_size_; }

 private:
  void normalize() {
    while (range_ < kTop) {
      range_ <<= 8;
      shift_low();
    }
  }
  void shift_low() {
    if (uint32_t(low_) < 0xFF000000u || (low_ >> 32) != 0) {
      const uint8_t carry = uint8_t(low_ >> 32);
      uint8_t c = cache_;
      do {
        out_.push_back(uint8_t(c + carry));
        c = 0xFF;
      } while (--cache_size_ != 0);
      cache_ = uint8_t(low_ >> 24);
    }
    ++cache_size_;
    low_ = (low_ & 0x00FFFFFFu) << 8;
  }
  uint64_t low_ = 0;
  uint32_t range_ = 0xFFFFFFFFu;
  uint8_t cache_ = 0;
  uint64_t cache_size_ = 1;
  std::vector<uint8_t> out_;
};

class Decoder {
 public:
  Decoder() = default;
  explicit Decoder(std::span<const uint8_t> in) : in_(in) {
    for (int i = 0; i < 4; ++i) code_ = (code_ << 8) | next();
  }
  int bit(Bit& m) {
    const uint32_t bound = (range_ >> kProbBits) * m.p;
    int b;
    if (code_ < bound) {
      range_ = bound;
      m.p = uint16_t(m.p + ((kProbOne - m.p) >> kAdaptShift));
      b = 0;
    } else {
      code_ -= bound;
      range_ -= bound;
      m.p = uint16_t(m.p - (m.p >> kAdaptShift));
      b = 1;
    }
    normalize();
    return b;
  }
  uint32_t raw(int count) {
    uint32_t value = 0;
    while (count > 0) {
      const int c = count > 16 ? 16 : count;
      count -= c;
      range_ >>= c;
      uint32_t part = code_ / range_;
      if (part >= (1u << c)) {  // only a corrupt stream gets here
        part = (1u << c) - 1;
        corrupt_ = true;
      }
      code_ -= part * range_;
      value = (value << c) | part;
      normalize();
    }
    return value;
  }
  bool overrun() const { return pos_ > in_.size() + 4 || corrupt_; }
  size_t position() const { return pos_; }

 private:
  void normalize() {
    while (range_ < kTop) {
      range_ <<= 8;
      code_ = (code_ << 8) | next();
    }
  }
  uint32_t next() {
    // The encoder's flush writes 4 bytes past the last needed one; reading up to 4 zeros past the
    // end is normal for a truncated tail, more is an overrun.
    const uint32_t b = pos_ < in_.size() ? in_[pos_] : 0u;
    ++pos_;
    return b;
  }
  std::span<const uint8_t> in_;
  size_t pos_ = 0;
  uint32_t range_ = 0xFFFFFFFFu, code_ = 0;
  bool corrupt_ = false;
};

// Unsigned integers as an adaptive Elias-gamma code: the bucket b = floor(log2(v + 1)) in unary
// (one adaptive bit per position), then the b low bits of v + 1 — the top `kModelledMantissa` of
// them adaptive per bucket, the rest raw.
class UIntModel {
 public:
  static constexpr int kMaxBucket = 31;
  static constexpr int kModelledMantissa = 2;
  void encode(Encoder& e, uint32_t v) {
    const uint64_t x = uint64_t(v) + 1;
    int b = 0;
    while ((x >> (b + 1)) != 0) ++b;
    for (int i = 0; i < b; ++i) e.bit(unary_[i], 1);
    if (b < kMaxBucket) e.bit(unary_[b], 0);
    int remaining = b;
    for (int j = 0; j < kModelledMantissa && remaining > 0; ++j) {
      --remaining;
      e.bit(mantissa_[b][j], int((x >> remaining) & 1));
    }
    if (remaining > 0) e.raw(uint32_t(x & ((uint64_t(1) << remaining) - 1)), remaining);
  }
  // Returns false (and 0) for a bucket beyond `max_bucket` (a corrupt stream).
  bool decode(Decoder& d, uint32_t& v, int max_bucket = kMaxBucket) {
    int b = 0;
    while (b < kMaxBucket && d.bit(unary_[b]) == 1) {
      if (++b > max_bucket) {
        v = 0;
        return false;
      }
    }
    uint64_t x = 1;
    int remaining = b;
    for (int j = 0; j < kModelledMantissa && remaining > 0; ++j) {
      --remaining;
      x = (x << 1) | uint64_t(d.bit(mantissa_[b][j]));
    }
    if (remaining > 0) x = (x << remaining) | d.raw(remaining);
    v = uint32_t(x - 1);
    return true;
  }

 private:
  Bit unary_[kMaxBucket];
  Bit mantissa_[kMaxBucket + 1][kModelledMantissa];
};

// Signed integers: a zero flag, a sign, and |v| - 1 with a UIntModel.
class IntModel {
 public:
  void encode(Encoder& e, int32_t v) {
    e.bit(zero_, v != 0);
    if (v == 0) return;
    e.bit(sign_, v < 0);
    mag_.encode(e, uint32_t(v < 0 ? -int64_t(v) : int64_t(v)) - 1);
  }
  bool decode(Decoder& d, int32_t& v, int max_bucket = 30) {
    v = 0;
    if (d.bit(zero_) == 0) return true;
    const int negative = d.bit(sign_);
    uint32_t m;
    if (!mag_.decode(d, m, max_bucket) || m >= 0x7FFFFFFFu) return false;
    v = negative ? -int32_t(m + 1) : int32_t(m + 1);
    return true;
  }

 private:
  Bit zero_, sign_;
  UIntModel mag_;
};

// A value in [0, n) with a truncated binary code (equiprobable symbols, at most 1 bit from
// log2 n): the first u = 2^(k+1) - n values take k bits, the others k + 1.
inline void encode_uniform(Encoder& e, uint32_t v, uint32_t n) {
  if (n <= 1) return;
  int k = 0;
  while ((uint64_t(1) << (k + 1)) <= n) ++k;
  const uint32_t u = uint32_t((uint64_t(1) << (k + 1)) - n);
  // Written as the decoder reads it (k bits, then maybe one more): raw(x, k + 1) would cut the
  // range differently from raw(., k) followed by raw(., 1).
  if (v < u) {
    e.raw(v, k);
  } else {
    e.raw((v + u) >> 1, k);
    e.raw((v + u) & 1, 1);
  }
}
inline uint32_t decode_uniform(Decoder& d, uint32_t n) {
  if (n <= 1) return 0;
  int k = 0;
  while ((uint64_t(1) << (k + 1)) <= n) ++k;
  const uint32_t u = uint32_t((uint64_t(1) << (k + 1)) - n);
  uint32_t v = d.raw(k);
  if (v >= u) v = ((v << 1) | d.raw(1)) - u;
  return v;
}

}  // namespace lodglobe::rc
