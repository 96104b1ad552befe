// Checks a GLB written by `atlas export` with third-party readers:
//   - the Khronos glTF validator (gltf-validator) must report no errors;
//   - Google's Draco decoder (draco3d) must decode every
//     KHR_draco_mesh_compression primitive to the counts its accessors claim,
//     and, with --triangles N, to N triangles in all;
//   - with --attributes A,B: each primitive carries those attributes, and
//     _CLASS values are whole numbers in {-1, 0, 1, 2}, _SLOPE_DEG in [0, 90];
//   - COLOR_0's accessor type is printed as "colour" (null without one).
// Usage: node check_glb.mjs FILE.glb [--triangles N] [--vertices N] [--draco|--plain] [--attributes A,B]
// Prints one JSON line of what it found; exits 1 on any failure.

import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';

const require = createRequire(import.meta.url);
const validator = require('gltf-validator');
const draco3d = require('draco3d');

function fail(message) {
  console.error(`check_glb: ${message}`);
  process.exit(1);
}

const args = process.argv.slice(2);
if (args.length < 1) fail('usage: check_glb.mjs FILE.glb [--triangles N] [--vertices N] [--draco|--plain] [--attributes A,B]');
const file = args[0];
const opts = { attributes: [] };
for (let i = 1; i < args.length; ++i) {
  const a = args[i];
  if (a === '--triangles') opts.triangles = Number(args[++i]);
  else if (a === '--vertices') opts.vertices = Number(args[++i]);
  else if (a === '--draco') opts.draco = true;
  else if (a === '--plain') opts.draco = false;
  else if (a === '--attributes') opts.attributes = args[++i].split(',').filter((s) => s.length > 0);
  else fail(`unknown argument ${a}`);
}

const bytes = new Uint8Array(readFileSync(file));

// 1. The Khronos validator.
const report = await validator.validateBytes(bytes, { maxIssues: 100 });
if (report.issues.numErrors > 0) {
  const errors = report.issues.messages.filter((m) => m.severity === 0).slice(0, 10);
  fail(`${file}: the glTF validator reports ${report.issues.numErrors} errors: ${JSON.stringify(errors)}`);
}

// 2. The GLB container by hand: JSON chunk, BIN chunk.
const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
if (view.getUint32(0, true) !== 0x46546c67) fail(`${file}: not a GLB (magic)`);
let offset = 12;
let json = null;
let bin = null;
while (offset + 8 <= bytes.length) {
  const length = view.getUint32(offset, true);
  const type = view.getUint32(offset + 4, true);
  const chunk = bytes.subarray(offset + 8, offset + 8 + length);
  if (type === 0x4e4f534a) json = JSON.parse(new TextDecoder().decode(chunk));
  else if (type === 0x004e4942) bin = chunk;
  offset += 8 + length;
}
if (!json) fail(`${file}: no JSON chunk`);

const decoderModule = await draco3d.createDecoderModule({});
let triangles = 0;
let vertices = 0;
let dracoPrimitives = 0;
const attributeRanges = {};
// COLOR_0's accessor as glTF declares it (componentType 5121 unsigned byte,
// 5123 unsigned short; normalized), when a primitive has one.
let colour = null;
for (const mesh of json.meshes ?? []) {
  for (const prim of mesh.primitives) {
    for (const name of opts.attributes) {
      if (!(name in prim.attributes)) fail(`${file}: primitive lacks attribute ${name}`);
    }
    if ('COLOR_0' in prim.attributes) {
      const a = json.accessors[prim.attributes.COLOR_0];
      colour = { componentType: a.componentType, normalized: a.normalized === true, type: a.type };
    }
    const positionCount = json.accessors[prim.attributes.POSITION].count;
    const indexCount = json.accessors[prim.indices].count;
    const ext = prim.extensions?.KHR_draco_mesh_compression;
    if (!ext) {
      triangles += indexCount / 3;
      vertices += positionCount;
      continue;
    }
    ++dracoPrimitives;
    const bv = json.bufferViews[ext.bufferView];
    const data = bin.subarray(bv.byteOffset ?? 0, (bv.byteOffset ?? 0) + bv.byteLength);
    const decoder = new decoderModule.Decoder();
    const buffer = new decoderModule.DecoderBuffer();
    buffer.Init(new Int8Array(data.buffer, data.byteOffset, data.byteLength), data.byteLength);
    if (decoder.GetEncodedGeometryType(buffer) !== decoderModule.TRIANGULAR_MESH) fail(`${file}: Draco data is not a mesh`);
    const dm = new decoderModule.Mesh();
    const status = decoder.DecodeBufferToMesh(buffer, dm);
    if (!status.ok()) fail(`${file}: draco3d cannot decode: ${status.error_msg()}`);
    if (dm.num_points() !== positionCount) {
      fail(`${file}: draco3d decoded ${dm.num_points()} points, the POSITION accessor says ${positionCount}`);
    }
    if (dm.num_faces() * 3 !== indexCount) {
      fail(`${file}: draco3d decoded ${dm.num_faces()} faces, the indices accessor says ${indexCount / 3}`);
    }
    for (const [name, id] of Object.entries(ext.attributes)) {
      const att = decoder.GetAttributeByUniqueId(dm, id);
      if (!att || att.ptr === 0) fail(`${file}: Draco data lacks attribute ${name} (id ${id})`);
      const values = new decoderModule.DracoFloat32Array();
      decoder.GetAttributeFloatForAllPoints(dm, att, values);
      let lo = Infinity;
      let hi = -Infinity;
      let whole = true;
      for (let i = 0; i < values.size(); ++i) {
        const v = values.GetValue(i);
        if (!Number.isFinite(v)) fail(`${file}: ${name} value ${i} is not finite`);
        lo = Math.min(lo, v);
        hi = Math.max(hi, v);
        if (!Number.isInteger(v)) whole = false;
      }
      decoderModule.destroy(values);
      attributeRanges[name] = { min: lo, max: hi, whole };
      if (name === '_CLASS' && (!whole || lo < -1 || hi > 2)) fail(`${file}: _CLASS values ${lo}..${hi} are not classes`);
      if (name === '_SLOPE_DEG' && (lo < 0 || hi > 90)) fail(`${file}: _SLOPE_DEG values ${lo}..${hi} outside [0, 90]`);
    }
    triangles += dm.num_faces();
    vertices += dm.num_points();
    decoderModule.destroy(dm);
    decoderModule.destroy(buffer);
    decoderModule.destroy(decoder);
  }
}

if (opts.draco === true && dracoPrimitives === 0) fail(`${file}: no Draco-compressed primitive`);
if (opts.draco === false && dracoPrimitives > 0) fail(`${file}: Draco-compressed, expected plain accessors`);
if (opts.triangles !== undefined && triangles !== opts.triangles) {
  fail(`${file}: ${triangles} triangles, expected ${opts.triangles}`);
}
if (opts.vertices !== undefined && vertices !== opts.vertices) {
  fail(`${file}: ${vertices} vertices, expected ${opts.vertices}`);
}
console.log(JSON.stringify({
  file, errors: report.issues.numErrors, warnings: report.issues.numWarnings, infos: report.issues.numInfos,
  draco_primitives: dracoPrimitives, vertices, triangles, attributes: attributeRanges, colour,
}));
