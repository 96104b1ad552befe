// The map's coordinate readout in the site's CRS. GET /v1/site (and the
// `site` of /v1/atlas) carries PROJ's affine map of the site CRS near the
// anchor (`readout`: crs = origin + x * d_dx + y * d_dy, in the CRS's axis
// order), so the page needs no projection library of its own.

// "IAU_2015:49900  Lat 18.4447123°  Lon 77.4508123°" for W's (x, y), or ''
// without a site.
export function siteReadout(site, x, y) {
  const r = site && site.readout;
  if (!r) return '';
  const parts = [r.crs];
  for (let i = 0; i < 2; i += 1) {
    const v = r.origin[i] + x * r.d_dx[i] + y * r.d_dy[i];
    const degrees = r.units[i] === 'degree';
    parts.push(`${r.axes[i]} ${degrees ? `${v.toFixed(7)}°` : `${v.toFixed(2)} m`}`);
  }
  return parts.join('  ');
}
