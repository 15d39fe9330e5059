#include <gtest/gtest.h>

#include "core/error.hpp"

namespace ppm {

TEST(Diagnostic, FormatsFileLineColumnKeyMessage) {
  Diagnostic d{"scene.yaml", 12, 5, "materials.soil.porosity", "must be in [0, 1), got 1.5"};
  EXPECT_EQ(d.format(), "scene.yaml:12:5: materials.soil.porosity: must be in [0, 1), got 1.5");
  Diagnostic no_col{"m.h5", 0, 0, "", "not an HDF5 file"};
  EXPECT_EQ(no_col.format(), "m.h5: not an HDF5 file");
}

TEST(InputError, JoinsAllDiagnosticsAndExitsWithTwo) {
  InputError e({{"a.yaml", 1, 1, "x", "bad"}, {"a.yaml", 2, 3, "y", "worse"}});
  EXPECT_STREQ(e.what(), "a.yaml:1:1: x: bad\na.yaml:2:3: y: worse");
  EXPECT_EQ(e.exit_code(), ExitCode::bad_input);
  EXPECT_EQ(NumericalError("diverged").exit_code(), ExitCode::numerical_failure);
}

}  // namespace ppm
