#include "ta/meshing/statistics_fields.hpp"

#include <catch2/catch.hpp>
#include <set>
#include <string>
#include <string_view>

using ta::meshing::kNoStatisticField;
using ta::meshing::kStatisticFields;
using ta::meshing::ScanStatistics;
using ta::meshing::StatisticField;
using ta::meshing::statisticFieldIndex;

TEST_CASE("every statistic field has its own name and member, a unit and a description") {
  std::set<std::string_view> names;
  ScanStatistics s;
  double value = 1;
  for (const StatisticField& f : kStatisticFields) {
    INFO(f.name);
    CHECK(names.insert(f.name).second);
    CHECK_FALSE(f.unit.empty());
    CHECK_FALSE(f.description.empty());
    // Distinct members: each row writes a value no other row has written.
    CHECK(s.*f.member == 0.0);
    s.*f.member = value++;
  }
  CHECK(names.size() == 12);
}

TEST_CASE("each statistic field's name ends in the suffix its unit gives it") {
  const auto suffix = [](std::string_view unit) -> std::string_view {
    if (unit == "m") return "_m";
    if (unit == "m2") return "_m2";
    if (unit == "%") return "_pct";
    if (unit == "deg") return "_deg";
    return "(unknown unit)";
  };
  for (const StatisticField& f : kStatisticFields) {
    INFO(f.name << " in " << f.unit);
    CHECK(f.name.ends_with(suffix(f.unit)));
  }
}

TEST_CASE("statisticFieldIndex finds every row by its name and nothing else") {
  for (std::size_t i = 0; i < std::size(kStatisticFields); ++i) {
    INFO(kStatisticFields[i].name);
    CHECK(statisticFieldIndex(kStatisticFields[i].name) == i);
  }
  CHECK(statisticFieldIndex("slope_histogram") == kNoStatisticField);
  CHECK(statisticFieldIndex("") == kNoStatisticField);
  CHECK(statisticFieldIndex("perimeter") == kNoStatisticField);
  static_assert(kStatisticFields[statisticFieldIndex("relief_m")].member ==
                &ScanStatistics::relief_m);
}
