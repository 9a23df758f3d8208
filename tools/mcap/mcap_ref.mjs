// Reference MCAP reader/writer for heed's tests (src/recording/mcap_test.cc), built on
// @mcap/core (McapIndexedReader / McapStreamReader / McapWriter), independent of heed.
//
//   node mcap_ref.mjs dump [--stream] [--no-messages] FILE...
//     JSON on stdout: {"topics": [{topic, schema_name, schema_encoding, message_encoding,
//     count, first, last}], "messages": [{topic, log_time, data (hex)}]} — the messages of all
//     files in log-time order (times as decimal strings). --stream: McapStreamReader (files
//     without a summary, or cut short); otherwise McapIndexedReader (summary required).
//     --each: a JSON array with one such object per file ({"error": ...} when unreadable).
//   node mcap_ref.mjs write OUT [--compression none|lz4|zstd] [--chunked 0|1] [--summary 0|1]
//                         [--chunk-size BYTES]
//     A synthetic ROS 2 recording: /sample (heed_test/msg/Sample, with a std_msgs/Header),
//     /chatter (std_msgs/msg/String, log times lagging so chunks overlap in time, a few out of
//     order) and /json_status (json, not ROS). lz4 chunks are compressed by the lz4 CLI (LZ4
//     frame format), zstd by @foxglove/wasm-zstd.
import { McapIndexedReader, McapStreamReader, McapWriter } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { parse as parseMessageDefinition } from "@foxglove/rosmsg";
import { MessageWriter } from "@foxglove/rosmsg2-serialization";
import { spawnSync } from "node:child_process";
import fs from "node:fs";
import { createRequire } from "node:module";

const require = createRequire(import.meta.url);

function hex(u8) {
  return Buffer.from(u8.buffer, u8.byteOffset, u8.byteLength).toString("hex");
}

class FileReadable {
  constructor(fd) {
    this.fd = fd;
  }
  async size() {
    return BigInt(fs.fstatSync(this.fd).size);
  }
  async read(offset, length) {
    const buf = Buffer.alloc(Number(length));
    fs.readSync(this.fd, buf, 0, Number(length), Number(offset));
    return new Uint8Array(buf.buffer, buf.byteOffset, buf.byteLength);
  }
}

async function dump(files, { stream, withMessages }) {
  // Returns the object described above.
  const decompressHandlers = await loadDecompressHandlers();
  const topics = new Map(); // key topic|schema|encoding -> info
  const messages = [];
  const take = (channel, schema, msg) => {
    const key = `${channel.topic}|${schema?.name ?? ""}|${channel.messageEncoding}`;
    let t = topics.get(key);
    if (!t) {
      t = {
        topic: channel.topic,
        schema_name: schema?.name ?? "",
        schema_encoding: schema?.encoding ?? "",
        message_encoding: channel.messageEncoding,
        count: 0,
        first: null,
        last: null,
      };
      topics.set(key, t);
    }
    if (!msg) return;
    t.count += 1;
    if (t.first === null || msg.logTime < t.first) t.first = msg.logTime;
    if (t.last === null || msg.logTime > t.last) t.last = msg.logTime;
    if (withMessages) messages.push({ topic: channel.topic, log_time: msg.logTime, data: hex(msg.data) });
  };
  for (const file of files) {
    if (stream) {
      const reader = new McapStreamReader({ decompressHandlers, validateCrcs: true });
      reader.append(new Uint8Array(fs.readFileSync(file)));
      const schemas = new Map();
      const channels = new Map();
      for (let rec; (rec = reader.nextRecord()); ) {
        if (rec.type === "Schema") schemas.set(rec.id, rec);
        else if (rec.type === "Channel") {
          channels.set(rec.id, rec);
          take(rec, schemas.get(rec.schemaId), null);
        } else if (rec.type === "Message") {
          const ch = channels.get(rec.channelId);
          take(ch, schemas.get(ch.schemaId), rec);
        }
      }
    } else {
      const fd = fs.openSync(file, "r");
      const reader = await McapIndexedReader.Initialize({
        readable: new FileReadable(fd),
        decompressHandlers,
      });
      for (const ch of reader.channelsById.values()) take(ch, reader.schemasById.get(ch.schemaId), null);
      for await (const msg of reader.readMessages({ validateCrcs: true })) {
        const ch = reader.channelsById.get(msg.channelId);
        take(ch, reader.schemasById.get(ch.schemaId), msg);
      }
      fs.closeSync(fd);
    }
  }
  // Log-time order across files (stable: file order within a time).
  messages.sort((a, b) => (a.log_time < b.log_time ? -1 : a.log_time > b.log_time ? 1 : 0));
  const out = {
    topics: [...topics.values()].map((t) => ({
      ...t,
      first: t.first === null ? "0" : t.first.toString(),
      last: t.last === null ? "0" : t.last.toString(),
    })),
    messages: messages.map((m) => ({ ...m, log_time: m.log_time.toString() })),
  };
  return out;
}

const kSampleDefinition = `std_msgs/Header header
float64 x
int32[] values
string label
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
`;

class BufferWritable {
  constructor() {
    this.chunks = [];
    this.pos = 0n;
  }
  async write(buffer) {
    this.chunks.push(Buffer.from(buffer));
    this.pos += BigInt(buffer.byteLength);
  }
  position() {
    return this.pos;
  }
}

async function write(out, { compression, chunked, summary, chunkSize }) {
  let compressChunk;
  if (compression === "zstd") {
    const zstd = require("@foxglove/wasm-zstd");
    await zstd.isLoaded;
    compressChunk = (data) => ({ compression: "zstd", compressedData: new Uint8Array(zstd.compress(data, 3)) });
  } else if (compression === "lz4") {
    compressChunk = (data) => {
      const r = spawnSync("lz4", ["-c", "-q"], { input: Buffer.from(data), maxBuffer: 1 << 30 });
      if (r.status !== 0) throw new Error(`lz4 failed: ${r.stderr}`);
      return { compression: "lz4", compressedData: new Uint8Array(r.stdout) };
    };
  }
  const writable = new BufferWritable();
  const writer = new McapWriter({
    writable,
    useChunks: chunked,
    chunkSize,
    compressChunk,
    useStatistics: summary,
    useSummaryOffsets: summary,
    repeatSchemas: summary,
    repeatChannels: summary,
    useAttachmentIndex: summary,
    useMetadataIndex: summary,
    useMessageIndex: chunked,
    useChunkIndex: summary,
  });
  await writer.start({ profile: "ros2", library: "mcap_ref.mjs" });
  const sampleWriter = new MessageWriter(parseMessageDefinition(kSampleDefinition, { ros2: true }));
  const stringWriter = new MessageWriter(parseMessageDefinition("string data", { ros2: true }));
  const sampleSchema = await writer.registerSchema({
    name: "heed_test/msg/Sample",
    encoding: "ros2msg",
    data: new TextEncoder().encode(kSampleDefinition),
  });
  const stringSchema = await writer.registerSchema({
    name: "std_msgs/msg/String",
    encoding: "ros2msg",
    data: new TextEncoder().encode("string data\n"),
  });
  const jsonSchema = await writer.registerSchema({
    name: "Status",
    encoding: "jsonschema",
    data: new TextEncoder().encode('{"type":"object"}'),
  });
  const sample = await writer.registerChannel({ topic: "/sample", schemaId: sampleSchema, messageEncoding: "cdr", metadata: new Map() });
  const chatter = await writer.registerChannel({ topic: "/chatter", schemaId: stringSchema, messageEncoding: "cdr", metadata: new Map() });
  const status = await writer.registerChannel({ topic: "/json_status", schemaId: jsonSchema, messageEncoding: "json", metadata: new Map() });
  const base = 1700000000000000000n;
  for (let i = 0; i < 400; ++i) {
    const t = base + BigInt(i) * 10000000n; // 100 Hz
    const sec = Number(t / 1000000000n);
    const nanosec = Number(t % 1000000000n);
    const values = Array.from({ length: i % 7 }, (_, k) => i * 10 + k);
    const data = sampleWriter.writeMessage({
      header: { stamp: { sec, nanosec }, frame_id: "vehicle" },
      x: i * 0.25,
      values: new Int32Array(values),
      label: `sample ${i}`,
    });
    await writer.addMessage({ channelId: sample, sequence: i, logTime: t, publishTime: t, data });
    if (i % 2 === 0) {
      // 120 ms behind, and every 10th pair swapped: chunks overlap in time, not in order.
      const lag = i % 20 === 0 ? 125000000n : 120000000n;
      const tc = t > base + lag ? t - lag : base;
      const text = stringWriter.writeMessage({ data: `hello ${i}` });
      await writer.addMessage({ channelId: chatter, sequence: i, logTime: tc, publishTime: tc, data: text });
    }
    if (i % 50 === 0) {
      const json = new TextEncoder().encode(JSON.stringify({ i }));
      await writer.addMessage({ channelId: status, sequence: i, logTime: t, publishTime: t, data: json });
    }
  }
  await writer.end();
  fs.writeFileSync(out, Buffer.concat(writable.chunks));
}

const args = process.argv.slice(2);
const cmd = args.shift();
const flag = (name, dflt) => {
  const i = args.indexOf(name);
  if (i < 0) return dflt;
  const v = args[i + 1];
  args.splice(i, 2);
  return v;
};
const has = (name) => {
  const i = args.indexOf(name);
  if (i < 0) return false;
  args.splice(i, 1);
  return true;
};
try {
  if (cmd === "dump") {
    const stream = has("--stream");
    const withMessages = !has("--no-messages");
    if (has("--each")) {
      // One result per file ({"error"} when the reference cannot read it), as a JSON array.
      const results = [];
      for (const f of args) {
        try {
          results.push(await dump([f], { stream, withMessages }));
        } catch (e) {
          results.push({ error: e.message });
        }
      }
      process.stdout.write(JSON.stringify(results));
    } else {
      process.stdout.write(JSON.stringify(await dump(args, { stream, withMessages })));
    }
  } else if (cmd === "write") {
    const compression = flag("--compression", "none");
    const chunked = flag("--chunked", "1") === "1";
    const summary = flag("--summary", "1") === "1";
    const chunkSize = Number(flag("--chunk-size", "4096"));
    await write(args[0], { compression, chunked, summary, chunkSize });
  } else {
    throw new Error(`usage: mcap_ref.mjs dump|write ... (got ${cmd})`);
  }
} catch (e) {
  process.stderr.write(`mcap_ref.mjs: ${e.message}\n`);
  process.exit(1);
}
