// Reference decoding of ROS 2 MCAP messages for heed's decoder tests, independent of heed:
// @mcap/core reads the file (chunks decompressed by @mcap/support), @foxglove/rosmsg parses
// the ros2msg schema and @foxglove/rosmsg2-serialization decodes the CDR.
//
// Usage: node cdr_golden.mjs FILE.mcap OUT_DIR [--max N]
// For the first N messages (default 20) of every channel, writes OUT_DIR/msg_K.bin (the CDR
// bytes as stored) and OUT_DIR/msg_K.json {"topic", "type", "definition" (the schema text),
// "value" (the decoded message: int64 exactly, typed arrays as arrays, times {sec, nanosec},
// non-finite floats null)}; OUT_DIR/count.txt holds the number written and
// OUT_DIR/skipped.txt one line per channel the reference cannot decode ("topic<TAB>why").
import { McapStreamReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import fs from "node:fs";
import path from "node:path";

function toJson(v) {
  if (v === null || v === undefined) return "null";
  if (typeof v === "bigint") return v.toString();
  if (typeof v === "number") return Number.isFinite(v) ? JSON.stringify(v) : "null";
  if (typeof v === "boolean" || typeof v === "string") return JSON.stringify(v);
  if (ArrayBuffer.isView(v) || Array.isArray(v)) {
    return "[" + Array.from(v, toJson).join(",") + "]";
  }
  const fields = Object.entries(v).map(([k, x]) => JSON.stringify(k) + ":" + toJson(x));
  return "{" + fields.join(",") + "}";
}

const [file, outDir, ...rest] = process.argv.slice(2);
if (!file || !outDir) {
  console.error("usage: node cdr_golden.mjs FILE.mcap OUT_DIR [--max N]");
  process.exit(2);
}
const max = rest[0] === "--max" ? Number(rest[1]) : 20;
fs.mkdirSync(outDir, { recursive: true });
const reader = new McapStreamReader({ decompressHandlers: await loadDecompressHandlers() });
reader.append(fs.readFileSync(file));
const schemas = new Map();
const channels = new Map();
const perChannel = new Map();
const skipped = [];
let k = 0;
for (let rec; (rec = reader.nextRecord()); ) {
  if (rec.type === "Schema") {
    schemas.set(rec.id, rec);
  } else if (rec.type === "Channel") {
    if (channels.has(rec.id)) continue;
    const schema = schemas.get(rec.schemaId);
    const text = new TextDecoder().decode(schema.data);
    let msgReader = null;
    try {
      msgReader = new MessageReader(parse(text, { ros2: true }));
    } catch (e) {
      skipped.push(`${rec.topic}\t${e.message.split("\n")[0]}`);
    }
    channels.set(rec.id, { topic: rec.topic, type: schema.name, text, msgReader });
  } else if (rec.type === "Message") {
    const ch = channels.get(rec.channelId);
    const n = perChannel.get(rec.channelId) ?? 0;
    if (!ch.msgReader || n >= max) continue;
    perChannel.set(rec.channelId, n + 1);
    const base = path.join(outDir, `msg_${k}`);
    fs.writeFileSync(base + ".bin", rec.data);
    const value = toJson(ch.msgReader.readMessage(rec.data));
    const head = `{"topic":${JSON.stringify(ch.topic)},"type":${JSON.stringify(ch.type)},`;
    const tail = `"definition":${JSON.stringify(ch.text)},"value":${value}}`;
    fs.writeFileSync(base + ".json", head + tail);
    ++k;
  }
}
fs.writeFileSync(path.join(outDir, "count.txt"), `${k}\n`);
fs.writeFileSync(path.join(outDir, "skipped.txt"), skipped.map((s) => s + "\n").join(""));
