// A scratch folder for each test: made fresh (emptied) on the test's first call, under
// the build tree, and removed once the test has ended.
#pragma once

#include <filesystem>
#include <string>

namespace pixent::test {

// The running gtest's folder, <build>/tests/scratch/<program>/<suite>.<test>; called from
// SetUpTestSuite, the suite's folder <build>/tests/scratch/<program>/<suite>.<pid> (the
// suite's tests may run in parallel processes), removed once the suite has ended. Made
// again if the test removed it.
std::filesystem::path scratch_dir();
// A file `name` in it.
std::string scratch_path(const std::string& name);

} // namespace pixent::test
