#pragma once
// Fast, bounds-checked scanning of ASCII text buffers (OBJ, MTL, ASCII PLY).
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string_view>

namespace owt::scan {

inline bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }
inline bool is_digit(char c) { return c >= '0' && c <= '9'; }

inline const char* skip_space(const char* p, const char* end) {
  while (p < end && is_space(*p)) ++p;
  return p;
}
inline const char* skip_line(const char* p, const char* end) {
  const void* nl = std::memchr(p, '\n', std::size_t(end - p));
  return nl ? static_cast<const char*>(nl) + 1 : end;
}
inline const char* line_end(const char* p, const char* end) {
  const void* nl = std::memchr(p, '\n', std::size_t(end - p));
  return nl ? static_cast<const char*>(nl) : end;
}

/// Parses a decimal floating-point number at p. Exact (correctly rounded): a fast path for up to
/// 15 significant digits and a small exponent (Clinger), std::from_chars otherwise.
/// Returns the position after the number, or nullptr when there is none.
inline const char* parse_double(const char* p, const char* end, double& out) {
  static const double pow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
  const char* s = p;
  bool neg = false;
  if (p < end && (*p == '-' || *p == '+')) neg = (*p++ == '-');
  uint64_t mant = 0;
  int digits = 0, frac_digits = 0;
  const char* q = p;
  while (q < end && *q == '0') ++q;  // leading zeros are not significant
  bool any = q > p;
  while (q < end && is_digit(*q)) { if (digits < 19) mant = mant * 10 + uint64_t(*q - '0'); ++digits; ++q; any = true; }
  int int_extra = digits > 19 ? digits - 19 : 0;
  if (q < end && *q == '.') {
    ++q;
    while (q < end && is_digit(*q)) {
      if (mant == 0 && *q == '0') { ++frac_digits; ++q; any = true; continue; }
      if (digits < 19) { mant = mant * 10 + uint64_t(*q - '0'); ++frac_digits; }
      ++digits;
      ++q;
      any = true;
    }
  }
  if (!any) {
    // inf / nan spelled out: let from_chars handle them (the caller rejects non-finite values).
    auto r = std::from_chars(s + (s < end && *s == '+'), end, out);
    return r.ec == std::errc() ? r.ptr : nullptr;
  }
  int exp10 = 0;
  if (q < end && (*q == 'e' || *q == 'E')) {
    const char* e = q + 1;
    bool eneg = false;
    if (e < end && (*e == '-' || *e == '+')) eneg = (*e++ == '-');
    if (e < end && is_digit(*e)) {
      int ev = 0;
      while (e < end && is_digit(*e)) { if (ev < 100000) ev = ev * 10 + (*e - '0'); ++e; }
      exp10 = eneg ? -ev : ev;
      q = e;
    }
  }
  int total_exp = exp10 - frac_digits + int_extra;
  if (digits <= 15 && total_exp >= -22 && total_exp <= 22) {
    double v = double(mant);
    v = total_exp < 0 ? v / pow10[-total_exp] : v * pow10[total_exp];
    out = neg ? -v : v;
    return q;
  }
  auto r = std::from_chars(s + (s < end && *s == '+'), end, out);
  if (r.ec == std::errc::result_out_of_range) { out = neg ? -HUGE_VAL : HUGE_VAL; return q; }
  return r.ec == std::errc() ? r.ptr : nullptr;
}

/// Parses a signed decimal integer; nullptr when there is none or it overflows int64.
inline const char* parse_int(const char* p, const char* end, int64_t& out) {
  bool neg = false;
  if (p < end && (*p == '-' || *p == '+')) neg = (*p++ == '-');
  if (p >= end || !is_digit(*p)) return nullptr;
  uint64_t v = 0;
  while (p < end && is_digit(*p)) {
    if (v > (uint64_t(INT64_MAX) - 9) / 10) return nullptr;
    v = v * 10 + uint64_t(*p++ - '0');
  }
  out = neg ? -int64_t(v) : int64_t(v);
  return p;
}

/// 1-based line number of position p in [begin, p) (for error messages only).
inline std::size_t line_of(const char* begin, const char* p) {
  std::size_t n = 1;
  for (const char* c = begin; c < p; ++c) n += (*c == '\n');
  return n;
}

}  // namespace owt::scan
