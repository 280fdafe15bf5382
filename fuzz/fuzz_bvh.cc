// libFuzzer target: the BVH parser on any bytes. It must return a Motion or throw
// FileFormatError / InvalidArgument; anything else (another exception, a crash, a
// sanitizer report, a non-finite value in the motion) is a bug.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "motionrecon/bvh.h"
#include "motionrecon/status.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace motionrecon;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const Motion m = ParseBvh(text, "fuzz.bvh", size % 2 ? 0.01 : kAutoScale);
    for (int f = 0; f < m.num_frames(); ++f) {
      const Vec3 r = m.root_position(f);
      if (!std::isfinite(r.x) || !std::isfinite(r.y) || !std::isfinite(r.z)) std::abort();
      for (int j = 0; j < m.num_joints(); ++j) {
        const Quat q = m.rotation(f, j);
        if (!std::isfinite(q.w) || !std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z))
          std::abort();
      }
    }
    // What was read writes and reads back, to the same shape (the writer and the reader agree).
    std::string again;
    try {
      again = FormatBvh(m);
    } catch (const InvalidArgument&) {
      return 0;  // a value the text format cannot hold (said so by name)
    }
    try {
      const Motion back = ParseBvh(again, "again.bvh", m.skeleton().file_unit());
      if (back.num_frames() != m.num_frames() || back.num_joints() != m.num_joints()) std::abort();
    } catch (const Error&) {
      std::abort();  // our own output refused by our reader
    }
  } catch (const FileFormatError&) {
  } catch (const InvalidArgument&) {
  }
  return 0;
}
