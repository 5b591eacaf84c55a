#include "datasets/number_format.h"

#include <charconv>
#include <cmath>

namespace auvslam {

void AppendDouble(double v, std::string* out) {
  char buf[32];
  auto [p, ec] = std::to_chars(buf, buf + sizeof(buf), v);
  out->append(buf, p);
}

std::string FormatDouble(double v) {
  std::string s;
  AppendDouble(v, &s);
  return s;
}

bool DoubleToInt(double v, int* out) {
  if (!(v >= -2147483648.0 && v <= 2147483647.0) || v != std::floor(v))
    return false;
  *out = static_cast<int>(v);
  return true;
}

bool ParseDouble(std::string_view t, double* v) {
  while (!t.empty() && (t.front() == ' ' || t.front() == '\t'))
    t.remove_prefix(1);
  while (!t.empty() &&
         (t.back() == ' ' || t.back() == '\t' || t.back() == '\r'))
    t.remove_suffix(1);
  if (!t.empty() && t.front() == '+') t.remove_prefix(1);
  if (t.empty()) return false;
  auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), *v);
  return ec == std::errc() && p == t.data() + t.size();
}

}  // namespace auvslam
