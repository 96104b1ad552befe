// The terrain classes' colours, one home for the viewer and the report
// (`atlas report`'s SVG figures, tools/svg_plot.hpp classColours, generated
// from the same class_colours.json by tools/CMakeLists.txt): Okabe and Ito's
// colour-blind-safe palette, and a grey for a submap no model has labelled.
// The page's CSS takes them as custom properties (applyClassColours), so the
// legend's swatches cannot drift from the map's and the 3D view's colours.

import CLASS_COLOURS from './class_colours.json' with { type: 'json' };

export { CLASS_COLOURS };

export const CLASS_NAMES = ['flat', 'hill', 'obstacles'];

// A submap's class name, or 'unclassified' when it has none.
export function classOf(submap) {
  return submap.class && submap.class.name ? submap.class.name : 'unclassified';
}

// The colour of a class name; unknown names are drawn as unclassified.
export function classColour(name) {
  return CLASS_COLOURS[name] || CLASS_COLOURS.unclassified;
}

// Sets --flat, --hill, --obstacles and --unclassified on `element` (the
// document's root), which viewer.css's swatches use.
export function applyClassColours(element) {
  for (const [name, colour] of Object.entries(CLASS_COLOURS)) element.style.setProperty(`--${name}`, colour);
}
