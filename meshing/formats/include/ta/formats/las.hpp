#pragma once
// LAS (ASPRS LIDAR Data Exchange Format) 1.2, 1.3 and 1.4, point data record
// formats 0-10, uncompressed. LAZ (the same header with compressed points)
// is recognised and refused, naming a conversion.
//
// LAS points are in the world (site) frame W: X = X_record x scale + offset.
// The reader takes each point into the sensor frame by the inverse of the
// scan's pose T_WS, in double precision, before narrowing it to float; the
// pose comes from the sidecar, a LAS file does not carry one.
//
// The reader never trusts a count in the input: the point count times the
// record length is checked against the file's size before anything is
// allocated. Every error names the byte offset ("las: byte 104") and what is
// wrong.

#include <string>
#include <string_view>

#include "ta/core/pose.hpp"
#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"

namespace ta::formats {

// Reads X, Y, Z (scale and offset applied), intensity (as float) and, in
// point formats 2, 3, 5, 7, 8 and 10, the red, green, blue colour (kept at
// 16 bits, as LAS stores it) of every point record; other fields and the (extended) variable length
// records are skipped. Errors: kInvalid for a malformed file (a major version other than 1 among
// them); kUnsupported for LAZ (compressed point formats) and versions 1.0, 1.1 and past 1.4.
Result<PointCloud> readLas(std::string_view bytes, const Pose& T_WS);

// True when `bytes` opens with "LASF" and its point format says compressed
// (LASzip sets bit 7, in some versions also bit 6, of the point data format id).
bool isLaz(std::string_view bytes);

// What to tell a user with a LAZ file: convert it to LAS, and how.
std::string lazConversionHint();

}  // namespace ta::formats
