#pragma once
// `atlas copy`: a whole atlas from one database into a new one, either
// backend to either (a SQLite file, a postgresql:// URL), row for row.

#include <cstddef>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "ta/core/result.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::storage {

// The atlas's tables in the order they are copied (every table before those
// that refer to it). Derived tables are not in it: SQLite's R*Tree is filled
// by its triggers as submaps arrive, PostgreSQL's footprints are generated
// columns, views are no tables. A migration that adds a table must add it
// here (tests/storage/copy_test.cpp holds the list to the schema, and
// copyAtlas refuses a source with a table it does not know).
const std::vector<std::string>& copiedTables();

struct CopiedTable {
  std::string table;
  std::size_t rows = 0;
};

struct CopyReport {
  std::vector<CopiedTable> tables;  // in copiedTables() order
  std::size_t rows = 0;             // all tables
  std::size_t bytes = 0;            // of the values copied
  CheckReport check;                // of the copy, before it was committed
};

// Where a copy is: the phase ("copy" while rows move, "check" while the copy
// is checked), and how far into it.
using CopyProgress =
    std::function<void(std::string_view phase, std::size_t done, std::size_t total)>;

// Copies the atlas at `from` into `to`, which must be new (a SQLite path where
// no file is, or an empty one; a PostgreSQL database without tables but
// PostGIS's) or an empty atlas (as Atlas::open creates it: no rows but the
// ones it writes itself) at this program's schema version.
//
// Faithful: every row with its ids, versions, times, blobs and stored
// checksums as they are in the source (a damaged source is not laundered:
// its stored checksums come along and the check below finds the damage).
// One exception, the scan queue's leases: a scan another process is meshing
// in the source ('processing' with a claim) is copied 'processing' with no
// claim token and no lease, so the copy's first claim takes it (its attempts
// stay counted); the source's claimant can store only into the source.
//
// All or nothing: the source is read in one read transaction (one snapshot;
// atlasd may go on writing beside it), the destination written in one write
// transaction, which commits only after (1) a digest of every table (row
// count and every value but the large blobs, which their stored checksums
// stand for) read back from the destination equals the source's, and (2)
// Atlas::check of the copy, inside that transaction, finds no issue. A
// failure or an interruption before the commit leaves the destination as it
// was found; a new one was first made an empty atlas (the schema, committed
// on its own), which a retried copy accepts, and a SQLite file this call
// created is removed again when it fails. The destination's id counters
// continue after the copied ids (PostgreSQL's identity sequences are moved
// past them; SQLite's next rowid follows the largest). A PostgreSQL copy is
// then opened once for writing, as atlasd would open it, so that what an open
// writes beside the tables (the site's spatial_ref_sys row) is there.
//
// Errors: kNotFound when `from` is a path with no file; kInvalid when `from`
// and `to` are the same; kConflict ("to") naming the table of a destination
// that is not empty, or kUnsupported for one that holds another program's
// tables or an atlas of another schema version, nothing changed; kCorrupt
// naming the table whose digest differs, or the check's first issues; the
// backends' errors (a bad URL, a database that does not exist) as they are,
// prefixed with the end ("from: ", "to: ").
Result<CopyReport> copyAtlas(const std::string& from, const std::string& to,
                             const CopyProgress& progress = {});

}  // namespace ta::storage
