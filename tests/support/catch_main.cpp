#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>
#include <string>

// In every test binary: ctest takes a ';' in a discovered name for a list
// separator, runs the name's first half, which Catch matches to no test,
// and passes, so such a test never runs.
TEST_CASE("no test of this binary has a semicolon in its name, which ctest would cut short") {
  for (const Catch::TestCase& test : Catch::getRegistryHub().getTestCaseRegistry().getAllTests()) {
    INFO(test.name);
    CHECK(test.name.find(';') == std::string::npos);
  }
}
