#include "ta/geo/raster_io.hpp"

#include <cpl_conv.h>
#include <cpl_error.h>
#include <cpl_vsi.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <system_error>

#include "ta/core/number_text.hpp"

namespace ta::geo {
namespace {

// GDAL prints its own errors by default; ours are one line naming the file,
// made from CPLGetLastErrorMsg. Registers drivers once.
void initGdal() {
  static std::once_flag once;
  std::call_once(once, [] {
    CPLSetErrorHandler(CPLQuietErrorHandler);
    // No .aux.xml side files: nothing is written outside the paths given.
    CPLSetConfigOption("GDAL_PAM_ENABLED", "NO");
    GDALAllRegister();
  });
}

std::string lastGdalError(const char* fallback) {
  const char* msg = CPLGetLastErrorMsg();
  std::string s = (msg != nullptr && *msg != '\0') ? msg : fallback;
  for (auto& c : s) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return s;
}

struct DatasetCloser {
  void operator()(GDALDataset* d) const { GDALClose(d); }
};
using DatasetPtr = std::unique_ptr<GDALDataset, DatasetCloser>;

// The CRS for a site-frame raster (raster_io.hpp): W's PROJ-made CRS when
// the atlas has a site, else a local engineering frame.
Result<OGRSpatialReference> siteCrs(const std::optional<SiteAnchor>& site, std::string& name) {
  if (site) {
    TA_ASSIGN_OR_RETURN(const std::string wkt, siteFrameWkt(*site));
    OGRSpatialReference projected;
    if (projected.importFromWkt(wkt.c_str()) != OGRERR_NONE)
      return Error::internal("site.crs", "GDAL does not read PROJ's WKT of the site frame");
    name = projected.GetName() != nullptr ? projected.GetName() : site->crs;
    return projected;
  }
  OGRSpatialReference local;
  name = "terrain-atlas site frame W";
  local.SetLocalCS(name.c_str());
  local.SetLinearUnits(SRS_UL_METER, 1.0);
  return local;
}

// Writes `grid` as a GeoTIFF at `target` (a file, or a /vsimem/ name);
// errors name `where`, with `code` (kIo for files, kInternal in memory).
Result<GeoTiffWritten> writeTiffAt(const std::string& target, const std::string& where,
                                   const DemGrid& grid, const std::optional<SiteAnchor>& site,
                                   ErrorCode code) {
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("GTiff");
  if (driver == nullptr) return Error{code, where, "GDAL has no GTiff driver"};
  GeoTiffWritten out;
  TA_ASSIGN_OR_RETURN(OGRSpatialReference srs, siteCrs(site, out.crs));
  const bool big = grid.ncols * grid.nrows * 4 > (std::size_t{3} << 30);
  const char* options[] = {"COMPRESS=DEFLATE", "TILED=YES", "PREDICTOR=3",
                           big ? "BIGTIFF=YES" : "BIGTIFF=NO", nullptr};
  CPLErrorReset();
  DatasetPtr ds(driver->Create(target.c_str(), static_cast<int>(grid.ncols),
                               static_cast<int>(grid.nrows), 1, GDT_Float32,
                               const_cast<char**>(options)));
  if (!ds)
    return Error{code, where, "cannot create the GeoTIFF: " + lastGdalError("unknown error")};
  auto fail = [&](const std::string& what) -> Error {
    return Error{code, where, what + ": " + lastGdalError("unknown error")};
  };
  // North-up: the first GDAL line is our northmost row.
  double gt[6] = {grid.x0_m, grid.cell_m,
                  0,         grid.y0_m + grid.cell_m * static_cast<double>(grid.nrows),
                  0,         -grid.cell_m};
  if (ds->SetGeoTransform(gt) != CE_None) return fail("setting the geotransform failed");
  if (ds->SetSpatialRef(&srs) != CE_None) return fail("setting the CRS failed");
  GDALRasterBand* band = ds->GetRasterBand(1);
  if (band->SetNoDataValue(kGeoTiffNodata) != CE_None) return fail("setting nodata failed");
  std::vector<float> line(grid.ncols);
  for (std::size_t y = 0; y < grid.nrows; ++y) {
    const std::size_t r = grid.nrows - 1 - y;
    for (std::size_t c = 0; c < grid.ncols; ++c) {
      const float h = grid.heights_m[r * grid.ncols + c];
      line[c] = std::isnan(h) ? static_cast<float>(kGeoTiffNodata) : h;
    }
    if (band->RasterIO(GF_Write, 0, static_cast<int>(y), static_cast<int>(grid.ncols), 1,
                       line.data(), static_cast<int>(grid.ncols), 1, GDT_Float32, 0, 0,
                       nullptr) != CE_None) {
      return fail("writing row " + std::to_string(y) + " failed");
    }
  }
  ds->FlushCache();
  if (CPLGetLastErrorType() == CE_Failure) return fail("writing failed");
  CPLErrorReset();
  ds.reset();  // closing writes the last tiles
  if (CPLGetLastErrorType() == CE_Failure) return fail("closing the GeoTIFF failed");
  return out;
}

}  // namespace

Result<RasterRead> readRaster(const std::filesystem::path& path) {
  initGdal();
  const std::string where = path.string();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return Error::notFound(where, "no such file");
  if (std::filesystem::is_directory(path, ec))
    return Error::invalid(where, "is a directory, not a raster");
  CPLErrorReset();
  DatasetPtr ds(static_cast<GDALDataset*>(
      GDALOpenEx(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY, nullptr, nullptr, nullptr)));
  if (!ds)
    return Error::invalid(where,
                          "not a raster GDAL can read (" + lastGdalError("unknown format") + ")");
  RasterRead out;
  out.driver = ds->GetDriver() != nullptr ? ds->GetDriver()->GetDescription() : "?";
  if (ds->GetRasterCount() != 1) {
    return Error::invalid(where, "has " + std::to_string(ds->GetRasterCount()) +
                                     " bands; a DEM is one band of heights");
  }
  double gt[6];
  if (ds->GetGeoTransform(gt) != CE_None) {
    return Error::invalid(where,
                          "has no geotransform: the cells' position in the site frame is unknown");
  }
  if (gt[2] != 0 || gt[4] != 0)
    return Error::invalid(where, "is rotated (geotransform terms 2 and 4 not 0)");
  const double cell = gt[1];
  if (!(cell > 0) || !std::isfinite(cell) || !std::isfinite(gt[5]) ||
      std::abs(std::abs(gt[5]) - cell) > 1e-9 * cell) {
    return Error::invalid(where, "cells are not square (" + shortNumber(gt[1]) + " x " +
                                     shortNumber(gt[5]) + "); the atlas DEM has square cells");
  }
  const auto ncols = static_cast<std::size_t>(ds->GetRasterXSize());
  const auto nrows = static_cast<std::size_t>(ds->GetRasterYSize());
  if (ncols == 0 || nrows == 0) return Error::invalid(where, "has no cells");
  if (ncols > kMaxDemCells / nrows) {
    return Error::tooLarge(where, std::to_string(ncols) + " x " + std::to_string(nrows) +
                                      " cells, over " + std::to_string(kMaxDemCells));
  }
  if (const OGRSpatialReference* srs = ds->GetSpatialRef(); srs != nullptr) {
    if (srs->GetName() != nullptr) out.crs = srs->GetName();
    // Degrees would be taken as metres: refuse rather than import nonsense.
    if (srs->IsGeographic()) {
      return Error::invalid(
          where, "is in a geographic CRS (" + out.crs +
                     ", degrees); the atlas DEM needs site-frame metres (reproject it first)");
    }
  }
  GDALRasterBand* band = ds->GetRasterBand(1);
  int has_nodata = 0;
  const double nodata = band->GetNoDataValue(&has_nodata);
  std::vector<float> rows(ncols * nrows);
  CPLErrorReset();
  if (band->RasterIO(GF_Read, 0, 0, static_cast<int>(ncols), static_cast<int>(nrows), rows.data(),
                     static_cast<int>(ncols), static_cast<int>(nrows), GDT_Float32, 0, 0,
                     nullptr) != CE_None) {
    return Error::io(where, "reading the band failed: " + lastGdalError("unknown error"));
  }
  const bool north_up = gt[5] < 0;
  DemGrid& g = out.grid;
  g.ncols = ncols;
  g.nrows = nrows;
  g.cell_m = cell;
  g.x0_m = gt[0];
  g.y0_m = north_up ? gt[3] + gt[5] * static_cast<double>(nrows) : gt[3];
  g.heights_m.resize(ncols * nrows);
  const float nodata_f = static_cast<float>(nodata);
  for (std::size_t r = 0; r < nrows; ++r) {
    // GDAL's first line is the north edge for a north-up raster; ours is the south.
    const std::size_t src = north_up ? nrows - 1 - r : r;
    for (std::size_t c = 0; c < ncols; ++c) {
      float h = rows[src * ncols + c];
      if (has_nodata && (h == nodata_f || (std::isnan(nodata) && std::isnan(h)))) {
        h = std::numeric_limits<float>::quiet_NaN();
      }
      if (std::isinf(h)) {
        return Error::invalid(where, "cell (" + std::to_string(c) + ", " + std::to_string(src) +
                                         ") holds an infinite height");
      }
      g.heights_m[r * ncols + c] = h;
    }
  }
  if (auto st = validateDemGrid(g, "dem"); !st.ok()) {
    Error e = st.error();
    e.where = where + ": " + e.where;
    return e;
  }
  return out;
}

Result<GeoTiffWritten> writeGeoTiff(const std::filesystem::path& path, const DemGrid& grid,
                                    const std::optional<SiteAnchor>& site) {
  initGdal();
  const std::string where = path.string();
  if (path.filename().empty()) return Error::io(where, "not a file name");
  if (auto st = validateDemGrid(grid, "dem"); !st.ok()) return st.error();
  const std::filesystem::path dir =
      path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  static std::atomic<unsigned> counter{0};
  const std::filesystem::path tmp =
      dir / ("." + path.filename().string() + ".tmp." + std::to_string(::getpid()) + "." +
             std::to_string(counter.fetch_add(1)) + ".tif");
  auto written = writeTiffAt(tmp.string(), where, grid, site, ErrorCode::kIo);
  std::error_code ec;
  if (!written.ok()) {
    std::filesystem::remove(tmp, ec);
    return written.error();
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    return Error::io(where, "cannot rename the finished GeoTIFF into place: " + ec.message());
  }
  return written;
}

Result<std::string> encodeGeoTiff(const DemGrid& grid, const std::optional<SiteAnchor>& site,
                                  std::string* crs_name) {
  initGdal();
  TA_RETURN_IF_ERROR(validateDemGrid(grid, "dem"));
  static std::atomic<unsigned> counter{0};
  const std::string name = "/vsimem/terrain-atlas-" + std::to_string(::getpid()) + "-" +
                           std::to_string(counter.fetch_add(1)) + ".tif";
  auto written = writeTiffAt(name, "geotiff", grid, site, ErrorCode::kInternal);
  if (!written.ok()) {
    VSIUnlink(name.c_str());
    return written.error();
  }
  vsi_l_offset size = 0;
  // Take the buffer (TRUE): GDAL lets go of it and the name, we free it.
  GByte* data = VSIGetMemFileBuffer(name.c_str(), &size, TRUE);
  if (data == nullptr) return Error::internal("geotiff", "GDAL's memory file vanished");
  std::string bytes(reinterpret_cast<const char*>(data), static_cast<std::size_t>(size));
  CPLFree(data);
  VSIUnlink(name.c_str());
  if (crs_name != nullptr) *crs_name = written->crs;
  return bytes;
}

}  // namespace ta::geo
