// The line protocol of the benchmark images (mpic/bench/report.hpp).
#include "mpic/bench/report.hpp"

namespace mpic::bench {

namespace {
constexpr std::uint32_t kDecimalBase = 10;
constexpr unsigned kBitsPerHexDigit = 4;
constexpr std::uint32_t kHexDigitMask = 0xF;
constexpr char kHexDigits[] = "0123456789abcdef";
constexpr std::size_t kMaxDecimalDigits = 10;  // of a std::uint32_t
// FNV-1a, 32 bit (http://www.isthe.com/chongo/tech/comp/fnv/).
constexpr std::uint32_t kFnvOffsetBasis = 2166136261u;
constexpr std::uint32_t kFnvPrime = 16777619u;
constexpr std::size_t kBytesPerWord32 = 4;
constexpr std::size_t kBytesPerWord64 = 8;
}  // namespace

LineWriter& LineWriter::str(const char* text) {
  for (; *text != '\0'; ++text) put(*text);
  return *this;
}

LineWriter& LineWriter::dec(std::uint32_t value) {
  char digits[kMaxDecimalDigits];
  std::size_t n = 0;
  do {
    digits[n++] = static_cast<char>('0' + value % kDecimalBase);
    value /= kDecimalBase;
  } while (value != 0);
  while (n > 0) put(digits[--n]);
  return *this;
}

LineWriter& LineWriter::hex32(std::uint32_t value) {
  for (unsigned shift = 32; shift > 0;) {
    shift -= kBitsPerHexDigit;
    put(kHexDigits[(value >> shift) & kHexDigitMask]);
  }
  return *this;
}

LineWriter& LineWriter::hex64(std::uint64_t value) {
  constexpr unsigned kHalfBits = 32;
  hex32(static_cast<std::uint32_t>(value >> kHalfBits));
  return hex32(static_cast<std::uint32_t>(value));
}

void LineWriter::end_line() {
  put('\n');
  flush();
}

void LineWriter::put(char c) {
  if (length_ == kCapacity) flush();
  buffer_[length_++] = c;
}

void LineWriter::flush() {
  if (length_ == 0) return;
  buffer_[length_] = '\0';
  sink_(buffer_);
  length_ = 0;
}

void print_outputs(Sink sink, const Kernel& kernel, std::uint32_t input_set) {
  const Output out = kernel.output();
  LineWriter line(sink);
  for (std::size_t i = 0; i < out.count; ++i) {
    if (i % kOutputWordsPerLine == 0) {
      if (i != 0) line.end_line();
      line.str("out ").str(kernel.name).str(" ").dec(input_set).str(" ");
      line.dec(static_cast<std::uint32_t>(i));
    }
    line.str(" ");
    if (out.width == WordWidth::k64) {
      line.hex64(static_cast<const std::uint64_t*>(out.data)[i]);
    } else {
      line.hex32(static_cast<const std::uint32_t*>(out.data)[i]);
    }
  }
  if (out.count != 0) line.end_line();
}

bool report_all_outputs(Sink sink, KernelTable table) {
  bool ok = true;
  for (const Kernel& kernel : table) {
    for (std::uint32_t set = 0; set < table.input_sets; ++set) {
      kernel.prepare(set);
      kernel.run();
      print_outputs(sink, kernel, set);
      const char* problem = kernel.check != nullptr ? kernel.check(set) : nullptr;
      if (problem != nullptr) {
        LineWriter(sink).str("error ").str(kernel.name).str(" ").dec(set).str(" ").str(problem)
            .end_line();
        ok = false;
      }
    }
  }
  return ok;
}

std::uint32_t output_hash(const Output& output) {
  const std::size_t bytes =
      output.count * (output.width == WordWidth::k64 ? kBytesPerWord64 : kBytesPerWord32);
  const auto* p = static_cast<const unsigned char*>(output.data);
  std::uint32_t hash = kFnvOffsetBasis;
  for (std::size_t i = 0; i < bytes; ++i) {
    hash = (hash ^ p[i]) * kFnvPrime;
  }
  return hash;
}

}  // namespace mpic::bench
