# bag/: ROS 2 bags as rovers record them, a room of its own (ta_bag,
# namespace ta::bag): the two storage formats (MCAP, with its zstd and lz4
# chunks; rosbag2's sqlite3 .db3, with zstd-compressed messages), the CDR of
# the messages a scan needs (sensor_msgs PointCloud2, the pose messages,
# tf2_msgs TFMessage), poses interpolated at a cloud's stamp, and the scans
# that come out. Depends on meshing's core types alone of ours; SQLite, zstd,
# lz4, zlib (CRC-32) and OpenSSL (SHA-1 of the UUIDv5 scan ids) privately.
add_library(ta_bag STATIC
  src/cdr.cpp
  src/messages.cpp
  src/decompress.cpp
  src/mcap.cpp
  src/db3.cpp
  src/bag_files.cpp
  src/pose_track.cpp
  src/scan_id.cpp
  src/bag_scans.cpp
)
target_include_directories(ta_bag PUBLIC include)
target_link_libraries(ta_bag
  PUBLIC ta_core
  PRIVATE ta_warnings ta_sanitize SQLite::SQLite3 zstd::libzstd_shared PkgConfig::LZ4 ZLIB::ZLIB
          OpenSSL::Crypto)
