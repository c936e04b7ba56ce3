// Helpers shared by the golden-vector tests of the model (kinematics, dynamics, polar task)
// and of the kernels (linalg_test_support.hpp): CSV parsing, run-time to compile-time joint
// count, and scalar conversions for the float, double and Fixed builds. Host-only test code.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "mpic/fixed/fixed_host.hpp"

namespace mpic::test {

/// The comma-separated fields of one CSV line.
inline std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream ss(line);
  std::string field;
  while (std::getline(ss, field, ',')) fields.push_back(field);
  return fields;
}

/// A CSV field as a double; anything else is a test failure (reported with its line).
inline double parse_double(const std::string& text, int line) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0') {
    ADD_FAILURE() << "line " << line << ": not a number: '" << text << "'";
  }
  return v;
}

/// Calls f(std::integral_constant<int, N>{}) for the run-time joint count n in 2..6.
template <typename F>
void with_joint_count(int n, F&& f) {
  switch (n) {
    case 2: f(std::integral_constant<int, 2>{}); break;
    case 3: f(std::integral_constant<int, 3>{}); break;
    case 4: f(std::integral_constant<int, 4>{}); break;
    case 5: f(std::integral_constant<int, 5>{}); break;
    case 6: f(std::integral_constant<int, 6>{}); break;
    default: ADD_FAILURE() << "unsupported joint count " << n;
  }
}

/// A double value in the type T (floating point: a cast; Fixed: rounded to nearest).
template <typename T>
T to_scalar(double v) {
  if constexpr (fx::is_fixed_v<T>) {
    return fx::from_double<T::kFracBits>(v);
  } else {
    return static_cast<T>(v);
  }
}

/// The value of v as a double.
template <typename T>
double to_real(T v) {
  if constexpr (fx::is_fixed_v<T>) {
    return fx::to_double(v);
  } else {
    return static_cast<double>(v);
  }
}

}  // namespace mpic::test
