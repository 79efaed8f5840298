// Command-line value parsing with clear one-line messages (see owt/flags.hpp).
#include <owt/error.hpp>
#include <owt/flags.hpp>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

namespace owt {

std::string short_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

namespace {
// Quotes user text for a message, cut to 40 characters.
std::string shown(const std::string& text) {
  return "'" + (text.size() > 40 ? text.substr(0, 40) + "..." : text) + "'";
}
// "<flag> '<text>'" or just "'<text>'" when the caller (CLI11) names the flag itself.
std::string subject(const std::string& flag, const std::string& text) {
  return flag.empty() ? shown(text) : flag + " " + shown(text);
}

// Parses the whole of `text` as a double (leading/trailing blanks allowed); false when it is not one.
bool whole_double(const std::string& text, double& v) {
  const char* s = text.c_str();
  char* end = nullptr;
  errno = 0;
  v = std::strtod(s, &end);
  if (end == s) return false;
  while (*end == ' ' || *end == '\t') ++end;
  if (*end != '\0') return false;
  if (errno == ERANGE && std::isinf(v)) return true;  // too large: reported as out of range
  return true;
}
}  // namespace

std::optional<std::array<double, 4>> parse_aoi(const std::string& s) {
  if (s.empty()) return std::nullopt;
  std::array<double, 4> a{};
  std::string t = s;
  for (char& c : t)
    if (c == ',') c = ' ';
  std::istringstream in(t);
  std::string word[4], rest;
  if (!(in >> word[0] >> word[1] >> word[2] >> word[3]) || (in >> rest))
    throw UsageError("--aoi " + shown(s) + ": expected xmin,ymin,xmax,ymax");
  for (int i = 0; i < 4; ++i)
    if (!whole_double(word[i], a[i]) || !std::isfinite(a[i]))
      throw UsageError("--aoi " + shown(s) + ": " + shown(word[i]) + " is not a finite number");
  if (!(a[0] < a[2] && a[1] < a[3]))
    throw UsageError("--aoi " + shown(s) + ": expected xmin,ymin,xmax,ymax with xmin < xmax and ymin < ymax");
  return a;
}

double parse_number_flag(const std::string& flag, const std::string& text, double lo, double hi) {
  double v = 0;
  if (!whole_double(text, v) || std::isnan(v)) throw UsageError(subject(flag, text) + ": not a number");
  if (!(v >= lo && v <= hi))
    throw UsageError(subject(flag, text) + ": out of range, expected " + short_number(lo) + " to " +
                     short_number(hi));
  return v;
}

int parse_int_flag(const std::string& flag, const std::string& text, int lo, int hi) {
  double v = 0;
  if (!whole_double(text, v) || std::isnan(v)) throw UsageError(subject(flag, text) + ": not a number");
  if (v != std::floor(v)) throw UsageError(subject(flag, text) + ": expected a whole number");
  if (!(v >= lo && v <= hi))
    throw UsageError(subject(flag, text) + ": out of range, expected " + std::to_string(lo) + " to " +
                     std::to_string(hi));
  return int(v);
}

}  // namespace owt
