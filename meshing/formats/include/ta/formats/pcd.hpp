#pragma once
// PCD, the Point Cloud Library's format, versions 0.6 and 0.7: DATA ascii,
// binary and binary_compressed (LZF, fields stored one after another).
//
// PCL's convention: the points are in a frame F and VIEWPOINT (tx ty tz qw qx
// qy qz) is the sensor's pose in F. The reader takes each point into the
// sensor frame by VIEWPOINT's inverse, in double precision, before narrowing
// it to float, and hands VIEWPOINT on as the scan's pose T_WS for callers
// with no sidecar to say otherwise.
//
// The reader never trusts a count in the input: WIDTH x HEIGHT is checked
// against the bytes that remain before anything is allocated. Every error
// names where it happened ("pcd: line 4", "pcd: byte 310") and what is wrong.

#include <string_view>

#include "ta/core/pose.hpp"
#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"

namespace ta::formats {

struct PcdCloud {
  PointCloud cloud;  // sensor frame: VIEWPOINT's inverse applied
  Pose viewpoint;    // VIEWPOINT (identity when the header has none)
};

// Reads x, y, z (each of any PCD type: F of size 4 or 8, I or U of size 1, 2,
// 4 or 8; with a COUNT above 1 the first value is taken) and `intensity` when
// present (stored as float), and the colour of an `rgb` or `rgba` field (PCL's
// 0x(AA)RRGGBB packed into an F 4 or U 4 value; ascii as that uint32 or the
// float; kept at 8 bits, alpha dropped; any other type is refused naming the
// header line); other fields are skipped. Organised clouds
// (HEIGHT > 1) keep their NaN points: the pipeline's crop drops them.
// Binary data is little-endian, as PCL writes it on every host it runs on.
Result<PcdCloud> readPcd(std::string_view bytes);

// True when `bytes` opens like a PCD header: "#" comment lines, then a
// VERSION or FIELDS line.
bool looksLikePcd(std::string_view bytes);

}  // namespace ta::formats
