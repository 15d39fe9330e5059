// libFuzzer target: Expression::parse and evaluation (boundary values "2.35e-8*t").
// Contract checked: bad text only throws ppm::ExpressionError with a position inside the
// text (or at its end); a parsed expression keeps its text, evaluates without UB at
// ordinary and extreme arguments, and one that claims not to depend on time (space)
// gives bitwise the same value for every t (x, y, z).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>

#include "core/expression.hpp"
#include "fuzz_common.hpp"

namespace {

bool same(double a, double b) {
  return (std::isnan(a) && std::isnan(b)) || std::memcmp(&a, &b, sizeof a) == 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  ppm::Expression e;
  try {
    e = ppm::Expression::parse(text);
  } catch (const ppm::ExpressionError& err) {
    if (err.position() > size)
      ppm::fuzz::violated("ExpressionError position " + std::to_string(err.position()) +
                          " beyond the text (" + std::to_string(size) + " bytes)");
    if (std::string(err.what()).empty()) ppm::fuzz::violated("ExpressionError without a message");
    return 0;
  } catch (const std::exception& err) {
    ppm::fuzz::violated(std::string("unexpected exception (not ExpressionError): ") + err.what());
  }
  if (e.text() != text) ppm::fuzz::violated("text() differs from the parsed text");
  constexpr double inf = std::numeric_limits<double>::infinity();
  constexpr double big = std::numeric_limits<double>::max();
  const double args[] = {0.0, 1.0,  -1.0, 0.5,  1e-300,
                         big, -big, inf,  -inf, std::numeric_limits<double>::quiet_NaN()};
  for (double a : args) {
    const double v = e(a, a, a, a);
    if (!e.depends_on_time() && !same(v, e(0.25, a, a, a)))
      ppm::fuzz::violated("value changes with t although depends_on_time() is false");
    if (!e.depends_on_space() && !same(v, e(a, 0.25, -3.0, 7.0)))
      ppm::fuzz::violated("value changes with x, y, z although depends_on_space() is false");
  }
  return 0;
}
