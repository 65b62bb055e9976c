// Text forms shared by everything that writes files or output for people and programs:
// hashes in hex, JSON strings, floats printed exactly, and the strict parsing of what
// files store as text. One home for each, so that a spec hash or a float reads the
// same in a header, an artifact and `tern inspect`.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>

namespace tern::gen {

// 16 lower-case hex digits, no prefix: "00ab...".
inline std::string hex64(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

// The inverse of hex64: exactly 16 lower-case hex digits.
inline bool parse_hex64(std::string_view s, uint64_t* out) {
  if (s.size() != 16) return false;
  uint64_t v = 0;
  for (char c : s) {
    int d;
    if (c >= '0' && c <= '9') d = c - '0';
    else if (c >= 'a' && c <= 'f') d = c - 'a' + 10;
    else return false;
    v = (v << 4) | static_cast<uint64_t>(d);
  }
  *out = v;
  return true;
}

// Decimal digits only (no sign or spaces), at most 2^32 - 1.
inline bool parse_u32(std::string_view s, uint32_t* out) {
  if (s.empty() || s.size() > 10) return false;
  uint64_t v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + static_cast<uint64_t>(c - '0');
  }
  if (v > 0xffffffffu) return false;
  *out = static_cast<uint32_t>(v);
  return true;
}

inline bool printable_ascii(std::string_view s) {
  for (char c : s)
    if (c < 0x20 || c > 0x7e) return false;
  return true;
}

// A JSON string literal, quotes included (control characters as \uXXXX or their short escapes).
inline std::string json_quote(std::string_view s) {
  std::string out = "\"";
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (ch) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (c < 0x20) {
          char b[8];
          std::snprintf(b, sizeof b, "\\u%04x", c);
          out += b;
        } else {
          out += ch;
        }
    }
  }
  return out + "\"";
}

// A double as printf's %a (exact, and a valid C/C++ double literal when finite).
inline std::string hex_float(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%a", v);
  return b;
}

// A float as an exact C++ hex-float literal with the f suffix, in its shortest form,
// e.g. 0x1.921fb6p+1f. Throws std::invalid_argument for NaN or infinity.
inline std::string hex_float_literal(float f) {
  if (!std::isfinite(f)) throw std::invalid_argument("hex_float_literal: not a finite float");
  static constexpr char kHex[] = "0123456789abcdef";
  uint32_t bits = 0;
  std::memcpy(&bits, &f, sizeof bits);
  std::string out = (bits >> 31) ? "-" : "";
  uint32_t exp = (bits >> 23) & 0xffu, man = bits & 0x7fffffu;
  if (exp == 0 && man == 0) return out + "0x0p+0f";
  int e = static_cast<int>(exp) - 127;
  if (exp == 0) {  // subnormal: normalise (the literal is still exact)
    e = -126;
    while (!(man & 0x800000u)) {
      man <<= 1;
      --e;
    }
    man &= 0x7fffffu;
  }
  std::string digits;
  const uint32_t m = man << 1;  // 24 bits: six hex digits
  for (int k = 5; k >= 0; --k) digits += kHex[(m >> (4 * k)) & 15u];
  while (!digits.empty() && digits.back() == '0') digits.pop_back();
  out += "0x1";
  if (!digits.empty()) out += "." + digits;
  out += "p";
  out += e < 0 ? "-" : "+";
  out += std::to_string(e < 0 ? -e : e);
  return out + "f";
}

// A double with printf's %.<digits>g (9 digits: every float round-trips).
inline std::string general_float(double v, int digits = 9) {
  char b[40];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}

}  // namespace tern::gen
