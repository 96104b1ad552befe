// Writes ROS 2 bag messages with writers we did not write: the CDR of each
// message with @foxglove/cdr, and an MCAP file of them with @mcap/core
// (chunks uncompressed, zstd by zstd-codec or lz4 frames by lz4js).
//   node write_bag.mjs PLAN.json
// PLAN.json: { "mcap": OUT.mcap or null, "cdr_dir": DIR or null,
//   "compression": "" | "zstd" | "lz4", "chunk_size": bytes,
//   "messages": [{ "topic", "type", "log_time_ns", "msg": {...} }] }
// A PointCloud2's msg names a raw file of float32 little-endian x y z
// triples ("points_file") and its layout: fields [{name, offset, datatype}],
// point_step, row_step, height, width, is_bigendian, is_dense, big_endian_cdr; a
// field named rgb or rgba gets a packed colour made of the point's index.
// With cdr_dir, message i's CDR is also written to DIR/<i>.cdr (the tests
// put those in a rosbag2 .db3). Run by tools_tests (tests/tools/bag_cli_test.cpp).
import { readFileSync, writeFileSync } from 'node:fs';
import { CdrWriter, EncapsulationKind } from '@foxglove/cdr';
import { McapWriter, TempBuffer } from '@mcap/core';
import lz4 from 'lz4js';
import zstdCodec from 'zstd-codec';

const FLOAT32 = 7;
const FLOAT64 = 8;

function writer(msg) {
  const kind = msg.big_endian_cdr ? EncapsulationKind.CDR_BE : EncapsulationKind.CDR_LE;
  return new CdrWriter({ kind });
}

function header(w, msg) {
  const ns = BigInt(msg.stamp_ns);
  w.int32(Number(ns / 1000000000n));
  w.uint32(Number(ns % 1000000000n));
  w.string(msg.frame_id ?? '');
}

function pose(w, p) {
  for (const v of p.t) w.float64(v);
  const [qw, qx, qy, qz] = p.q;
  for (const v of [qx, qy, qz, qw]) w.float64(v);
}

function pointCloud2(msg) {
  const raw = readFileSync(msg.points_file);
  const xyz = new Float32Array(raw.buffer.slice(raw.byteOffset, raw.byteOffset + raw.length));
  const n = xyz.length / 3;
  const { height, width, point_step, row_step, fields } = msg;
  if (height * width !== n) throw new Error(`height x width ${height * width} != ${n} points`);
  const data = new Uint8Array(Math.max(0, (height - 1) * row_step + width * point_step));
  // Padding bytes that no field covers get a pattern, so a reader that reads them shows.
  data.fill(0xa5);
  const view = new DataView(data.buffer);
  const little = !msg.is_bigendian;
  for (let r = 0; r < height; ++r) {
    for (let c = 0; c < width; ++c) {
      const i = r * width + c;
      const base = r * row_step + c * point_step;
      for (const f of fields) {
        if (f.name === 'rgb' || f.name === 'rgba') {
          // PCL's packed colour, its 4 bytes whether FLOAT32 or UINT32
          // (bagPackedRgb in tests/support/bag_writer.hpp).
          const alpha = f.name === 'rgba' ? 0xff000000 : 0;
          const rgb = (((i * 37) % 256) << 16) | (((i * 91) % 256) << 8) | ((i * 13) % 256);
          const packed = (alpha | rgb) >>> 0;
          view.setUint32(base + f.offset, packed, little);
          continue;
        }
        const k = { x: 0, y: 1, z: 2 }[f.name];
        const v = k === undefined ? i % 251 : xyz[3 * i + k];
        if (f.datatype === FLOAT32) view.setFloat32(base + f.offset, v, little);
        else if (f.datatype === FLOAT64) view.setFloat64(base + f.offset, v, little);
        else if (f.datatype === 2) view.setUint8(base + f.offset, v);
        else if (f.datatype === 4) view.setUint16(base + f.offset, v, little);
        else throw new Error(`datatype ${f.datatype} not written`);
      }
    }
  }
  const w = writer(msg);
  header(w, msg);
  w.uint32(height);
  w.uint32(width);
  w.sequenceLength(fields.length);
  for (const f of fields) {
    w.string(f.name);
    w.uint32(f.offset);
    w.uint8(f.datatype);
    w.uint32(1);
  }
  w.uint8(msg.is_bigendian ? 1 : 0);
  w.uint32(point_step);
  w.uint32(row_step);
  w.uint8Array(data, true);
  w.uint8(msg.is_dense ? 1 : 0);
  return w.data;
}

function encode(type, msg) {
  const w = writer(msg);
  switch (type) {
    case 'sensor_msgs/msg/PointCloud2':
      return pointCloud2(msg);
    case 'geometry_msgs/msg/PoseStamped':
      header(w, msg);
      pose(w, msg.pose);
      return w.data;
    case 'geometry_msgs/msg/PoseWithCovarianceStamped':
      header(w, msg);
      pose(w, msg.pose);
      w.float64Array(msg.covariance, false);
      return w.data;
    case 'nav_msgs/msg/Odometry':
      header(w, msg);
      w.string(msg.child_frame_id ?? '');
      pose(w, msg.pose);
      w.float64Array(msg.covariance, false);
      w.float64Array(new Array(6).fill(0), false);
      w.float64Array(new Array(36).fill(0), false);
      return w.data;
    case 'tf2_msgs/msg/TFMessage':
      w.sequenceLength(msg.transforms.length);
      for (const t of msg.transforms) {
        header(w, t);
        w.string(t.child_frame_id);
        pose(w, t.pose);
      }
      return w.data;
    default:
      throw new Error(`type ${type} not written`);
  }
}

const plan = JSON.parse(readFileSync(process.argv[2], 'utf8'));
const encoded = plan.messages.map((m) => encode(m.type, m.msg));
if (plan.cdr_dir) encoded.forEach((bytes, i) => writeFileSync(`${plan.cdr_dir}/${i}.cdr`, bytes));

if (plan.mcap) {
  let zstd = null;
  if (plan.compression === 'zstd') {
    zstd = await new Promise((resolve) => zstdCodec.ZstdCodec.run((z) => resolve(new z.Simple())));
  }
  const compressChunk = plan.compression
    ? (data) => ({
        compression: plan.compression,
        compressedData: plan.compression === 'zstd' ? zstd.compress(data, 3) : lz4.compress(data),
      })
    : undefined;
  const buffer = new TempBuffer();
  const mcap = new McapWriter({
    writable: buffer,
    useChunks: true,
    chunkSize: plan.chunk_size ?? 1024 * 1024,
    compressChunk,
  });
  await mcap.start({ profile: 'ros2', library: 'terrain-atlas tests' });
  const channels = new Map();
  for (const [i, m] of plan.messages.entries()) {
    if (!channels.has(m.topic)) {
      const schemaId = await mcap.registerSchema({
        name: m.type,
        encoding: 'ros2msg',
        data: new TextEncoder().encode(''),
      });
      channels.set(
        m.topic,
        await mcap.registerChannel({
          topic: m.topic,
          schemaId,
          messageEncoding: 'cdr',
          metadata: new Map(),
        }),
      );
    }
    const t = BigInt(m.log_time_ns);
    await mcap.addMessage({
      channelId: channels.get(m.topic),
      sequence: i,
      logTime: t,
      publishTime: t,
      data: encoded[i],
    });
  }
  await mcap.end();
  writeFileSync(plan.mcap, buffer.get());
}
