#include "ta/core/result.hpp"

#include <catch2/catch.hpp>

#include "ta/core/exit_code.hpp"
#include "ta/core/ids.hpp"
#include "ta/core/pose.hpp"

namespace {

ta::Result<int> half(int v) {
  if (v % 2 != 0) return ta::Error::invalid("v", "odd");
  return v / 2;
}

ta::Result<int> quarter(int v) {
  TA_ASSIGN_OR_RETURN(const int h, half(v));
  TA_ASSIGN_OR_RETURN(const int q, half(h));
  return q;
}

}  // namespace

TEST_CASE("Result propagates the first error with its field and detail") {
  REQUIRE(quarter(8).ok());
  CHECK(quarter(8).value() == 2);
  const auto r = quarter(6);
  REQUIRE_FALSE(r.ok());
  CHECK(r.error().code == ta::ErrorCode::kInvalid);
  CHECK(r.error().message() == "v: odd");
  CHECK(std::string(ta::errorCodeName(ta::ErrorCode::kNotFound)) == "not_found");
}

TEST_CASE("scan ids parse the canonical UUID form and reject everything else") {
  const auto id = ta::ScanId::parse("3F2B8C1E-0D4A-4E5B-9C6D-7E8F9A0B1C2D");
  REQUIRE(id.ok());
  CHECK(id->str() == "3f2b8c1e-0d4a-4e5b-9c6d-7e8f9a0b1c2d");
  CHECK_FALSE(id->isNil());
  CHECK_FALSE(ta::ScanId::parse("3f2b8c1e-0d4a-4e5b-9c6d-7e8f9a0b1c2").ok());
  CHECK_FALSE(ta::ScanId::parse("3f2b8c1e+0d4a-4e5b-9c6d-7e8f9a0b1c2d").ok());
  CHECK_FALSE(ta::ScanId::parse("3f2b8c1e-0d4a-4e5b-9c6d-7e8f9a0b1c2g").ok());
  CHECK(ta::ScanId::parse("", "x").error().where == "x");
}

TEST_CASE("pose validation names the quaternion when it is not unit") {
  ta::Pose pose;
  CHECK(ta::validatePose(pose).ok());
  pose.rotation = Eigen::Quaterniond(1.07, 0, 0, 0);
  const auto s = ta::validatePose(pose);
  REQUIRE_FALSE(s.ok());
  CHECK(s.error().where == "pose.q");
  CHECK_THAT(s.error().detail, Catch::Contains("1.07"));
  pose.rotation = Eigen::Quaterniond::Identity();
  pose.translation_m.x() = std::numeric_limits<double>::quiet_NaN();
  CHECK(ta::validatePose(pose).error().where == "pose.t");
}

TEST_CASE("exitCodeFor gives the exit code README documents for each kind of error") {
  CHECK(ta::exitCodeFor(ta::ErrorCode::kInvalid) == 2);
  CHECK(ta::exitCodeFor(ta::ErrorCode::kUnsupported) == 2);
  CHECK(ta::exitCodeFor(ta::ErrorCode::kUnprocessable) == 2);
  CHECK(ta::exitCodeFor(ta::ErrorCode::kTooLarge) == 2);
  CHECK(ta::exitCodeFor(ta::ErrorCode::kNotFound) == 3);
  CHECK(ta::exitCodeFor(ta::ErrorCode::kCorrupt) == 4);
  CHECK(ta::exitCodeFor(ta::ErrorCode::kIo) == 5);
  for (const auto code :
       {ta::ErrorCode::kConflict, ta::ErrorCode::kPrecondition, ta::ErrorCode::kBusy,
        ta::ErrorCode::kUnauthorized, ta::ErrorCode::kForbidden, ta::ErrorCode::kInternal}) {
    INFO(ta::errorCodeName(code));
    CHECK(ta::exitCodeFor(code) == 1);
  }
}
