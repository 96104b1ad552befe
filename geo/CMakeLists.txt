# geo: the site on its body. PROJ (site CRSs and every transform between W
# and a real CRS) and GDAL (rasters: the coarse DEM read from any raster, a
# DemGrid written as GeoTIFF) live here and nowhere else; below storage, so
# the atlas checks a site before it stores one, and the api and the tools
# write the same GeoTIFF.
add_library(ta_geo STATIC
  src/site.cpp
  src/raster_io.cpp
)
target_include_directories(ta_geo PUBLIC include)
target_link_libraries(ta_geo
  PUBLIC ta_core
  PRIVATE ta_warnings ta_sanitize PROJ::proj GDAL::GDAL)
