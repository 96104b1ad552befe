#pragma once
// Rasters through GDAL, the one place GDAL types live: the coarse DEM read
// from any single-band raster GDAL opens, and a DemGrid written as GeoTIFF.
//
// Georeferencing. The atlas keeps rasters in the site frame W (x east,
// y north, metres). A raster read here must already be in W: its
// geotransform is taken as W coordinates (north-up or south-up, square
// cells, no rotation); its CRS, if any, is reported but not reprojected,
// and a geographic one (degrees) is refused.
// A GeoTIFF written here carries W in its geotransform (not resampled), and
// as CRS:
//  - with a site anchor: W's own CRS as PROJ makes it (geo/site.hpp
//    siteFrameWkt): an orthographic projection of the site CRS's geographic
//    CRS centred on the anchor, whose easting and northing are W's x and y
//    (heights are W's z, metres above the site origin), so gdalinfo names
//    the body, its datum and the anchor;
//  - otherwise: a local engineering CRS ("terrain-atlas site frame W",
//    metres, x east, y north), which GIS tools show as a local frame.

#include <filesystem>
#include <optional>
#include <string>

#include "ta/core/dem_grid.hpp"
#include "ta/core/result.hpp"
#include "ta/geo/site.hpp"

namespace ta::geo {

struct RasterRead {
  DemGrid grid;
  std::string driver;  // GDAL's short name: "GTiff", "AAIGrid", ...
  std::string crs;     // the raster's CRS name, empty if none
};

// Reads band 1 of `path` as heights in W; the band's nodata value (and any
// NaN) becomes NaN. Errors, all naming the file: kNotFound (no such file),
// kInvalid (not a raster GDAL reads, not exactly one band, a rotated or
// non-square or missing geotransform, an infinite height, the limits of
// ta/core/dem_grid.hpp, a geographic CRS), kTooLarge (past kMaxDemCells), kIo (a read failed).
Result<RasterRead> readRaster(const std::filesystem::path& path);

struct GeoTiffWritten {
  std::string crs;  // what was written: the projection's name or the local frame's
};

// Writes `grid` (validated) as a single-band float32 GeoTIFF (deflate,
// tiled) with nodata -9999 where heights are NaN, georeferenced as above,
// to a temporary file beside `path` renamed over it when complete: nothing
// else is created or left behind. Errors: kIo naming the file.
Result<GeoTiffWritten> writeGeoTiff(const std::filesystem::path& path, const DemGrid& grid,
                                    const std::optional<SiteAnchor>& site);

// The same GeoTIFF as bytes (built in GDAL's memory file system, nothing on
// disk), for answers over HTTP. Errors: kInvalid for a grid
// validateDemGrid refuses; kInternal when GDAL fails.
Result<std::string> encodeGeoTiff(const DemGrid& grid, const std::optional<SiteAnchor>& site,
                                  std::string* crs_name = nullptr);

inline constexpr double kGeoTiffNodata = -9999.0;

}  // namespace ta::geo
