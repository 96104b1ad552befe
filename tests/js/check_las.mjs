// Reads a LAS file with loaders.gl's LAS loader (LAS 1.2 and 1.3, point
// formats 0-3) and prints one JSON line: the point count, the positions
// with scale and offset applied (doubles: fp64), the intensities and, for
// the formats with colour, the red, green, blue of each point as loaders.gl
// gives them at 8 bits (its colorDepth 16: each 16-bit channel / 256).
//   node check_las.mjs FILE.las
// Run by tools_tests (tests/tools/readers_cli_test.cpp), so that the tests'
// LAS writer, and so our reader, is checked against a reader we did not write.
import { readFileSync } from 'node:fs';
import { parse } from '@loaders.gl/core';
import { LASLoader } from '@loaders.gl/las';

const [, , path] = process.argv;
const bytes = readFileSync(path);
const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.length);
const data = await parse(buffer, LASLoader, { worker: false, las: { fp64: true, colorDepth: 16 } });
const positions = data.attributes.POSITION.value;
const intensity = data.attributes.intensity ? Array.from(data.attributes.intensity.value) : [];
// COLOR_0 is RGBA, alpha 255: only the three channels are printed.
const rgba = data.attributes.COLOR_0 ? Array.from(data.attributes.COLOR_0.value) : [];
const colour = rgba.filter((_, i) => i % 4 !== 3);
console.log(
  JSON.stringify({
    count: positions.length / 3,
    positions: Array.from(positions),
    intensity,
    colour,
  }),
);
