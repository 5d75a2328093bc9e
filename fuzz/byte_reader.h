// Turns fuzzer bytes into values, deterministically, without running out.
#ifndef JOINTLIMITS_FUZZ_BYTE_READER_H_
#define JOINTLIMITS_FUZZ_BYTE_READER_H_

#include <cstdint>
#include <cstring>

namespace jointlimits::fuzz {

class ByteReader {
 public:
  ByteReader(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  bool empty() const { return pos_ >= size_; }
  uint8_t Byte() { return pos_ < size_ ? data_[pos_++] : 0; }
  float Float() {
    uint32_t bits = 0;
    for (int i = 0; i < 4; ++i) bits = (bits << 8) | Byte();
    float f;
    std::memcpy(&f, &bits, sizeof f);
    return f;
  }
  /// A value in [lo, hi] from two bytes.
  double Range(double lo, double hi) {
    const uint16_t v = static_cast<uint16_t>(Byte() << 8 | Byte());
    return lo + (hi - lo) * (v / 65535.0);
  }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
};

}  // namespace jointlimits::fuzz

#endif  // JOINTLIMITS_FUZZ_BYTE_READER_H_
