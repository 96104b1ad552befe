#include "ta/storage/report_data.hpp"

#include "atlas_access.hpp"
#include "ta/formats/sidecar.hpp"

namespace ta::storage {

Result<std::vector<ReportSubmap>> reportSubmaps(Atlas& atlas) {
  TA_ASSIGN_OR_RETURN(auto r, AtlasAccess::impl(atlas).reader());
  TA_ASSIGN_OR_RETURN(
      Query st,
      r.db().prepare("SELECT " + submapColumns() +
                     ", c.sidecar, EXISTS (SELECT 1 FROM scan_points p WHERE p.scan_row = "
                     "c.id) FROM submaps s JOIN scans c ON c.id = s.scan_row ORDER BY s.id"));
  return collectRows<ReportSubmap>(st, [](Statement& row) -> Result<ReportSubmap> {
    ReportSubmap out;
    TA_ASSIGN_OR_RETURN(out.record, submapFromRow(row));
    auto meta = formats::parseSidecar(row.columnText(kSubmapColumnCount));
    if (meta.ok()) out.truth = meta->truth;
    out.raw_kept = row.columnInt(kSubmapColumnCount + 1) != 0;
    return out;
  });
}

}  // namespace ta::storage
