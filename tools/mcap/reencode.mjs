// Rewrites a ROS 2 MCAP recording (cdr messages, ros2msg schemas) with the same messages in
// another MCAP message encoding, written by real writers independent of heed: @mcap/core's
// McapWriter, protobufjs for protobuf (schema: a FileDescriptorSet from
// protobufjs/ext/descriptor), JSON.stringify for json. For heed's tests
// (src/recording/mcap_encodings_test.cc): a json or protobuf recording must give the cases of
// the ROS 2 one.
//
//   node reencode.mjs jsonschema|json|protobuf IN.mcap OUT.mcap [IN2.mcap OUT2.mcap ...]
//
// jsonschema: json messages with a JSON Schema derived from the ros2msg definition (schema
//   name as in ROS, e.g. geometry_msgs/msg/PoseStamped; integers "integer", floats "number",
//   uint8[] a base64 string, times {sec, nanosec});
// json: the same messages, schemaless (uint8[] as arrays of numbers);
// protobuf: package = the ROS package, message = the ROS type (geometry_msgs.PoseStamped),
//   int8/16/32 -> int32, uint8/16/32 -> uint32, float32 -> float, float64 -> double,
//   uint8[] -> bytes, arrays -> repeated, time/duration -> builtin_interfaces.Time/Duration.
// Log and publish times, sequences and channel order are kept.
import { McapStreamReader, McapWriter } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import fs from "node:fs";
import { createRequire } from "node:module";

const require = createRequire(import.meta.url);
const protobuf = require("protobufjs");
const descriptor = require("protobufjs/ext/descriptor");

const [mode, ...files] = process.argv.slice(2);
if (files.length === 0 || files.length % 2 !== 0 || !["jsonschema", "json", "protobuf"].includes(mode)) {
  console.error("usage: node reencode.mjs jsonschema|json|protobuf IN.mcap OUT.mcap [IN OUT ...]");
  process.exit(2);
}

// "geometry_msgs/msg/Pose" -> ["geometry_msgs", "Pose"]
function split(name) {
  const parts = name.split("/");
  return [parts[0], parts[parts.length - 1]];
}
const kTime = { sec: "int32", nanosec: "uint32" };
const kInts = new Set(["int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64", "byte", "char"]);
const kFloats = new Set(["float32", "float64"]);

// Plain JSON values of a decoded message (typed arrays -> arrays, BigInt -> Number).
function plain(v, bytesAs) {
  if (typeof v === "bigint") return Number(v);
  if (v instanceof Uint8Array) return bytesAs === "base64" ? Buffer.from(v).toString("base64") : Array.from(v);
  if (ArrayBuffer.isView(v)) return Array.from(v, (x) => (typeof x === "bigint" ? Number(x) : x));
  if (Array.isArray(v)) return v.map((x) => plain(x, bytesAs));
  if (v && typeof v === "object") {
    const o = {};
    for (const [k, x] of Object.entries(v)) o[k] = plain(x, bytesAs);
    return o;
  }
  return v;
}

function jsonSchemaOf(defs, def) {
  const props = {};
  for (const f of def.definitions) {
    if (f.isConstant) continue;
    let s;
    if (f.type === "time" || f.type === "duration") {
      s = { type: "object", properties: { sec: { type: "integer" }, nanosec: { type: "integer" } } };
    } else if (f.isComplex) {
      s = jsonSchemaOf(defs, defs.find((d) => d.name === f.type));
    } else if (f.type === "bool") {
      s = { type: "boolean" };
    } else if (kInts.has(f.type)) {
      s = { type: "integer" };
    } else if (kFloats.has(f.type)) {
      s = { type: "number" };
    } else {
      s = { type: "string" };
    }
    if (f.isArray) {
      s = f.type === "uint8" ? { type: "string", contentEncoding: "base64" } : { type: "array", items: s };
    }
    props[f.name] = s;
  }
  return { type: "object", properties: props };
}

function protobufRoot(defs, rootName) {
  const root = new protobuf.Root();
  const added = new Set();
  const ns = (pkg) => root.lookup(pkg) || root.define(pkg);
  const addTime = (name) => {
    if (added.has(`builtin_interfaces.${name}`)) return;
    added.add(`builtin_interfaces.${name}`);
    const t = new protobuf.Type(name);
    t.add(new protobuf.Field("sec", 1, "int32"));
    t.add(new protobuf.Field("nanosec", 2, "uint32"));
    ns("builtin_interfaces").add(t);
  };
  const add = (rosName, def) => {
    const [pkg, msg] = split(rosName);
    if (added.has(`${pkg}.${msg}`)) return;
    added.add(`${pkg}.${msg}`);
    const t = new protobuf.Type(msg);
    let n = 1;
    for (const f of def.definitions) {
      if (f.isConstant) continue;
      let type;
      if (f.type === "time" || f.type === "duration") {
        const tn = f.type === "time" ? "Time" : "Duration";
        addTime(tn);
        type = `.builtin_interfaces.${tn}`;
      } else if (f.isComplex) {
        const [p, m] = split(f.type);
        add(f.type, defs.find((d) => d.name === f.type));
        type = `.${p}.${m}`;
      } else if (f.type === "bool") type = "bool";
      else if (["int8", "int16", "int32", "char"].includes(f.type)) type = "int32";
      else if (["uint8", "uint16", "uint32", "byte"].includes(f.type)) type = "uint32";
      else if (f.type === "int64") type = "int64";
      else if (f.type === "uint64") type = "uint64";
      else if (f.type === "float32") type = "float";
      else if (f.type === "float64") type = "double";
      else type = "string";
      if (f.isArray && f.type === "uint8") t.add(new protobuf.Field(f.name, n++, "bytes"));
      else t.add(new protobuf.Field(f.name, n++, type, f.isArray ? "repeated" : undefined));
    }
    ns(pkg).add(t);
  };
  add(rootName, defs[0]);
  root.resolveAll();
  return root;
}

const decompressHandlers = await loadDecompressHandlers();
async function reencode(input, output) {
  const reader = new McapStreamReader({ decompressHandlers: decompressHandlers, validateCrcs: true });
  reader.append(new Uint8Array(fs.readFileSync(input)));
  const chunks = [];
  let position = 0n;
  const writer = new McapWriter({
    writable: {
      async write(b) {
        chunks.push(Buffer.from(b));
        position += BigInt(b.byteLength);
      },
      position: () => position,
    },
    useChunks: true,
    chunkSize: 256 * 1024,
  });
  await writer.start({ profile: "", library: "reencode.mjs" });
  const schemas = new Map(); // input schema id -> {reader, encode, outId}
  const channels = new Map(); // input channel id -> {outId, schema}
  for (let rec; (rec = reader.nextRecord()); ) {
    if (rec.type === "Schema") {
      const text = new TextDecoder().decode(rec.data);
      const defs = parse(text, { ros2: true });
      const s = { reader: new MessageReader(defs) };
      if (mode === "protobuf") {
        const root = protobufRoot(defs, rec.name);
        const [pkg, msg] = split(rec.name);
        const type = root.lookupType(`${pkg}.${msg}`);
        const set = root.toDescriptor("proto3");
        // protobufjs writes one file per package without imports; add them, as protoc would.
        const files = set.file.map((f) => [f.package ?? "", f.name]);
        for (const f of set.file) {
          const deps = new Set(f.dependency ?? []);
          const visit = (m) => {
            for (const fld of m.field ?? []) {
              if (!fld.typeName) continue;
              const name = fld.typeName.replace(/^\./, "");
              let best = null;
              for (const [pkg, file] of files) {
                if (name.startsWith(pkg + ".") && (!best || pkg.length > best[0].length)) best = [pkg, file];
              }
              if (best && best[1] !== f.name) deps.add(best[1]);
            }
            for (const n of m.nestedType ?? []) visit(n);
          };
          for (const m of f.messageType ?? []) visit(m);
          f.dependency = [...deps];
        }
        s.encode = (v) => type.encode(type.fromObject(plain(v, "bytes"))).finish();
        s.outId = await writer.registerSchema({
          name: `${pkg}.${msg}`,
          encoding: "protobuf",
          data: descriptor.FileDescriptorSet.encode(set).finish(),
        });
      } else {
        const bytesAs = mode === "jsonschema" ? "base64" : "array";
        s.encode = (v) => new TextEncoder().encode(JSON.stringify(plain(v, bytesAs)));
        s.outId =
          mode === "jsonschema"
            ? await writer.registerSchema({
                name: rec.name,
                encoding: "jsonschema",
                data: new TextEncoder().encode(JSON.stringify(jsonSchemaOf(defs, defs[0]))),
              })
            : 0;
      }
      schemas.set(rec.id, s);
    } else if (rec.type === "Channel") {
      const s = schemas.get(rec.schemaId);
      const outId = await writer.registerChannel({
        topic: rec.topic,
        schemaId: s.outId,
        messageEncoding: mode === "protobuf" ? "protobuf" : "json",
        metadata: rec.metadata,
      });
      channels.set(rec.id, { outId, schema: s });
    } else if (rec.type === "Message") {
      const ch = channels.get(rec.channelId);
      const data = ch.schema.encode(ch.schema.reader.readMessage(rec.data));
      await writer.addMessage({
        channelId: ch.outId,
        sequence: rec.sequence,
        logTime: rec.logTime,
        publishTime: rec.publishTime,
        data,
      });
    }
  }
  await writer.end();
  fs.writeFileSync(output, Buffer.concat(chunks));
}
for (let i = 0; i < files.length; i += 2) await reencode(files[i], files[i + 1]);
