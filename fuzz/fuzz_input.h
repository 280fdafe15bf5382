// Reads typed values from a fuzzer's bytes, front to back; past the end, zeros.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace motionrecon::fuzz {

class Input {
 public:
  Input(const uint8_t* data, size_t size) : data_(data), size_(size) {}

  uint8_t Byte() { return pos_ < size_ ? data_[pos_++] : 0; }
  // An integer in [lo, hi].
  int Int(int lo, int hi) {
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v = (v << 8) | Byte();
    return lo + static_cast<int>(v % static_cast<uint32_t>(hi - lo + 1));
  }
  // Any double, NaN and infinities included (the raw bits).
  double RawDouble() {
    uint64_t bits = 0;
    for (int i = 0; i < 8; ++i) bits = (bits << 8) | Byte();
    double v;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  }
  // Mostly ordinary values in [-scale, scale], sometimes raw bits.
  double Double(double scale) {
    const uint8_t kind = Byte();
    if (kind < 16) return RawDouble();
    return scale * (static_cast<double>(Int(-1000000, 1000000)) / 1000000.0);
  }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
};

}  // namespace motionrecon::fuzz
