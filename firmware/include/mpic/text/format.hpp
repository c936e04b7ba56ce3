// Heap-free text for messages that leave the firmware (a configuration ack's detail): a fixed
// buffer writer and printf's "%.6g" of a double, exactly as C's printf gives it (glibc), so that
// the host and a target without a C library's float printing write the same text.
//
// format_g6: the double's exact value (sign, 11-bit exponent, 53-bit significand, read from its
// bits) as a ratio of two big integers, scaled by a power of ten into [1, 10), six decimal
// digits by long division, rounded to nearest with ties to even on the exact remainder; then
// printf's %g rules: exponent X of the rounded value, fixed notation if -4 <= X < 6, else
// d.ddddde+XX (at least two exponent digits); trailing zeros and a trailing point removed;
// "nan", "inf", "-inf", "0", "-0". Integer operations on fixed arrays only (BigUint: 40 words
// of 32 bits, enough for 2^1074 and 10^324); not constant-time (configuration path, not the
// control step).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace mpic::text {

/// Appends to a fixed buffer, always NUL-terminated; what does not fit is dropped.
class Writer {
 public:
  Writer(char* buffer, std::size_t capacity) : buf_(buffer), cap_(capacity) {
    if (cap_ > 0) buf_[0] = '\0';
  }
  Writer& str(const char* s) {
    for (; *s != '\0'; ++s) put(*s);
    return *this;
  }
  Writer& put(char c) {
    if (len_ + 1 < cap_) {
      buf_[len_++] = c;
      buf_[len_] = '\0';
    }
    return *this;
  }
  Writer& dec(std::int64_t v) {
    char digits[20];
    int n = 0;
    std::uint64_t u = v < 0 ? std::uint64_t{0} - static_cast<std::uint64_t>(v) : static_cast<std::uint64_t>(v);
    do {
      digits[n++] = static_cast<char>('0' + u % 10u);
      u /= 10u;
    } while (u != 0u);
    if (v < 0) put('-');
    while (n > 0) put(digits[--n]);
    return *this;
  }
  std::size_t size() const { return len_; }

 private:
  char* buf_;
  std::size_t cap_;
  std::size_t len_ = 0;
};

namespace detail {

/// An unsigned integer of kWords 32-bit words, little-endian.
struct BigUint {
  static constexpr int kWords = 40;
  std::uint32_t w[kWords] = {};

  void set(std::uint64_t v) {
    for (std::uint32_t& x : w) x = 0;
    w[0] = static_cast<std::uint32_t>(v);
    w[1] = static_cast<std::uint32_t>(v >> 32);
  }
  void mul_small(std::uint32_t m) {
    std::uint64_t carry = 0;
    for (std::uint32_t& x : w) {
      const std::uint64_t p = static_cast<std::uint64_t>(x) * m + carry;
      x = static_cast<std::uint32_t>(p);
      carry = p >> 32;
    }
  }
  void shift_left(int bits) {  // bits >= 0
    const int words = bits / 32, rest = bits % 32;
    for (int i = kWords - 1; i >= 0; --i) {
      const int j = i - words;
      std::uint32_t v = j >= 0 ? w[j] << rest : 0u;
      if (rest != 0 && j - 1 >= 0) v |= w[j - 1] >> (32 - rest);
      w[i] = v;
    }
  }
  int compare(const BigUint& o) const {
    for (int i = kWords - 1; i >= 0; --i)
      if (w[i] != o.w[i]) return w[i] < o.w[i] ? -1 : 1;
    return 0;
  }
  void subtract(const BigUint& o) {  // *this >= o
    std::int64_t borrow = 0;
    for (int i = 0; i < kWords; ++i) {
      const std::int64_t d = static_cast<std::int64_t>(w[i]) - o.w[i] - borrow;
      borrow = d < 0 ? 1 : 0;
      w[i] = static_cast<std::uint32_t>(d + (borrow << 32));
    }
  }
};

/// floor(n / d) for n < 10 d, and n -= that multiple of d.
inline int divide_digit(BigUint& n, const BigUint& d) {
  int q = 0;
  while (n.compare(d) >= 0) {
    n.subtract(d);
    ++q;
  }
  return q;
}

}  // namespace detail

/// Appends printf's "%.6g" of x (see the top of this file).
inline void format_g6(Writer& out, double x) {
  constexpr int kDigits = 6;
  std::uint64_t bits = 0;
  static_assert(sizeof bits == sizeof x, "binary64");
  std::memcpy(&bits, &x, sizeof bits);
  const bool negative = (bits >> 63) != 0;
  const int biased = static_cast<int>((bits >> 52) & 0x7FFu);
  std::uint64_t m = bits & ((std::uint64_t{1} << 52) - 1);
  if (biased == 0x7FF) {
    if (m != 0) {
      out.str(negative ? "-nan" : "nan");
    } else {
      out.str(negative ? "-inf" : "inf");
    }
    return;
  }
  if (negative) out.put('-');
  if (biased == 0 && m == 0) {
    out.put('0');
    return;
  }
  int e2 = biased == 0 ? -1074 : biased - 1075;  // x = m 2^e2
  if (biased != 0) m |= std::uint64_t{1} << 52;
  // x = num / den exactly.
  detail::BigUint num, den;
  num.set(m);
  den.set(1);
  if (e2 >= 0) {
    num.shift_left(e2);
  } else {
    den.shift_left(-e2);
  }
  // Scale into [1, 10): x = (num / den) 10^k.
  int k = 0;
  {
    detail::BigUint ten_den = den;
    ten_den.mul_small(10);
    while (num.compare(ten_den) >= 0) {  // x >= 10
      den.mul_small(10);
      ten_den.mul_small(10);
      ++k;
    }
    while (num.compare(den) < 0) {  // x < 1
      num.mul_small(10);
      --k;
    }
  }
  int digits[kDigits + 1];
  for (int i = 0; i < kDigits; ++i) {
    digits[i] = detail::divide_digit(num, den);
    num.mul_small(10);
  }
  // Round on the exact remainder rem (num is now 10 rem): 2 rem against den, i.e. num against
  // 5 den.
  detail::BigUint den5 = den;
  den5.mul_small(5);
  const int c = num.compare(den5);
  const bool up = c > 0 || (c == 0 && (digits[kDigits - 1] % 2) != 0);
  if (up) {
    int i = kDigits - 1;
    while (i >= 0 && digits[i] == 9) digits[i--] = 0;
    if (i >= 0) {
      ++digits[i];
    } else {  // 9.99999x -> 10.0000
      digits[0] = 1;
      for (int j = 1; j < kDigits; ++j) digits[j] = 0;
      ++k;
    }
  }
  int last = kDigits - 1;  // the last nonzero digit
  while (last > 0 && digits[last] == 0) --last;
  if (k < -4 || k >= kDigits) {
    out.put(static_cast<char>('0' + digits[0]));
    if (last > 0) {
      out.put('.');
      for (int i = 1; i <= last; ++i) out.put(static_cast<char>('0' + digits[i]));
    }
    out.put('e').put(k < 0 ? '-' : '+');
    const int a = k < 0 ? -k : k;
    if (a < 10) out.put('0');
    out.dec(a);
    return;
  }
  if (k < 0) {
    out.str("0.");
    for (int i = 0; i < -k - 1; ++i) out.put('0');
    for (int i = 0; i <= last; ++i) out.put(static_cast<char>('0' + digits[i]));
    return;
  }
  for (int i = 0; i <= k; ++i) out.put(static_cast<char>('0' + digits[i]));
  if (last > k) {
    out.put('.');
    for (int i = k + 1; i <= last; ++i) out.put(static_cast<char>('0' + digits[i]));
  }
}

}  // namespace mpic::text
