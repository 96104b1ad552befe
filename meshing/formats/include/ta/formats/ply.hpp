#pragma once
// PLY (Greg Turk's format): the point reader and the one writer every PLY
// output goes through (point clouds, submap meshes, merged region meshes).
//
// The reader never trusts a count in the input: an element count is checked
// against the bytes that remain before anything is allocated. Every error
// names where it happened ("ply: byte 212") and what is wrong.

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "ta/core/mesh.hpp"
#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"

namespace ta::formats {

enum class PlyEncoding { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

// Reads the `vertex` element of a PLY file: x, y, z as float or double (any
// PLY scalar type is accepted), `intensity` kept when present (any scalar
// type, stored as float), the colour when `red`, `green` and `blue` are all
// uchar (kept at 8 bits) or all ushort (16 bits) (any other colour type, or
// a channel missing, is refused naming the header line; an ascii channel
// that is not a whole number of its type names its line), other vertex
// properties and other elements skipped.
Result<PointCloud> readPly(std::string_view bytes);

// Writes x, y, z as float (and intensity as float, and red, green, blue as
// uchar or ushort at the colour's depth, when the cloud has them).
std::string writePly(const PointCloud& cloud, PlyEncoding encoding);

// Writes the mesh as binary little-endian PLY: float x, y, z per vertex (and
// a float `intensity` and uchar or ushort red, green, blue when the mesh has
// them) and a `vertex_indices` list
// (uchar count, uint index) per face.
std::string writeMeshPly(const Mesh& mesh);

// The PLY writer: the header from the elements and comments, then the caller
// writes each element's rows in declared order, value by value, in the
// property types it declared. Ascii rows are the values' shortest round-trip
// text joined by single spaces; binary rows are the values' bytes in the
// declared byte order. The writer does not check the rows against the header
// (its callers are our own writers, with tests).
class PlyWriter {
 public:
  enum class Scalar : std::uint8_t { kUchar, kUshort, kInt, kUint, kFloat, kDouble };

  struct Property {
    std::string name;
    Scalar type = Scalar::kFloat;
  };

  // One element of the header. `vertex_indices` puts a `property list uchar
  // uint vertex_indices` before the other properties (a face element).
  struct Element {
    std::string name;
    std::size_t count = 0;
    std::vector<Property> properties;
    bool vertex_indices = false;
  };

  PlyWriter(PlyEncoding encoding, const std::vector<Element>& elements,
            const std::vector<std::string>& comments = {});

  // Reserves room for `bytes` more bytes of rows.
  void reserve(std::size_t bytes) { out_.reserve(out_.size() + bytes); }

  void put(float v);
  void put(double v);
  void put(std::uint8_t v);
  void put(std::uint16_t v);
  void put(std::int32_t v);
  void put(std::uint32_t v);
  // A colour's three channels as `channel` (kUchar or kUshort).
  void putColour(const Rgb& colour, Scalar channel);
  // A face's vertex_indices list: the count 3 (uchar) and three uint indices.
  void putTriangle(const Triangle& t);
  // Ends a row: a line end in ascii, nothing in binary.
  void endRow();

  // The bytes written since the last take() (the header first); the writer
  // is empty afterwards and takes more rows, so a file can be sent in pieces.
  std::string take() { return std::exchange(out_, {}); }
  // The bytes a take() would return now.
  std::size_t size() const { return out_.size(); }

 private:
  void separate();
  template <typename T>
  void putBinary(T v);

  std::string out_;
  PlyEncoding encoding_;
  bool swap_ = false;         // binary byte order differs from the host's
  bool row_started_ = false;  // ascii: a value is on the current line
};

}  // namespace ta::formats
