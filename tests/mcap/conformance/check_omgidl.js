// Decodes every message of an MCAP recording whose channel has an `omgidl` schema with Foxglove's own decoder
// (@foxglove/omgidl-parser + @foxglove/omgidl-serialization), as Foxglove Studio would, and prints one line per
// topic, for tests/bag (pbd::bag recordings):
//   TOPIC <topic> <schema name> <messages decoded> <failures>
//   FIRST <topic> <JSON of the first decoded message>       (bigints as strings, typed arrays as arrays)
//   FAIL <topic> <sequence> <error>                          (at most 5 per topic)
//   node check_omgidl.js FILE
"use strict";
const fs = require("node:fs");
const { McapIndexedReader } = require("@mcap/core");
const { FileHandleReadable } = require("@mcap/nodejs");
const { parseIDL } = require("@foxglove/omgidl-parser");
const { MessageReader } = require("@foxglove/omgidl-serialization");
const zstd = require("@foxglove/wasm-zstd");
const lz4mod = require("@foxglove/wasm-lz4");
const lz4 = lz4mod.default || lz4mod;

const json = (v) =>
  JSON.stringify(v, (k, x) => (typeof x === "bigint" ? x.toString() : ArrayBuffer.isView(x) ? Array.from(x) : x));

async function main() {
  const [file] = process.argv.slice(2);
  await zstd.isLoaded;
  await lz4.isLoaded;
  const decompressHandlers = {
    zstd: (buf, size) => zstd.decompress(buf, Number(size)),
    lz4: (buf, size) => lz4(buf, Number(size)),
  };
  const handle = await fs.promises.open(file, "r");
  const out = [];
  try {
    const reader = await McapIndexedReader.Initialize({ readable: new FileHandleReadable(handle), decompressHandlers });
    const readers = new Map();   // channel id -> {topic, name, reader, ok, fail, first}
    for (const ch of reader.channelsById.values()) {
      const sc = reader.schemasById.get(ch.schemaId);
      if (!sc || sc.encoding !== "omgidl") continue;
      const text = new TextDecoder().decode(sc.data);
      const entry = { topic: ch.topic, name: sc.name, ok: 0, fail: 0, first: undefined, fails: [] };
      try {
        entry.reader = new MessageReader(sc.name, parseIDL(text));
      } catch (e) {
        entry.error = String(e && e.message ? e.message : e).replace(/\n/g, " | ");
      }
      readers.set(ch.id, entry);
    }
    for await (const m of reader.readMessages({ validateCrcs: true })) {
      const e = readers.get(m.channelId);
      if (!e) continue;
      if (!e.reader) { e.fail++; continue; }
      try {
        const v = e.reader.readMessage(m.data);
        if (e.first === undefined) e.first = v;
        e.ok++;
      } catch (err) {
        e.fail++;
        if (e.fails.length < 5) e.fails.push(`FAIL ${e.topic} ${m.sequence} ${String(err && err.message ? err.message : err).replace(/\n/g, " | ")}`);
      }
    }
    for (const e of readers.values()) {
      out.push(`TOPIC ${e.topic} ${e.name} ${e.ok} ${e.fail}`);
      if (e.error) out.push(`FAIL ${e.topic} schema ${e.error}`);
      out.push(...e.fails);
      if (e.first !== undefined) out.push(`FIRST ${e.topic} ${json(e.first)}`);
    }
  } finally {
    await handle.close();
  }
  out.push("DONE");
  process.stdout.write(out.join("\n") + "\n");
}

main().catch((e) => {
  process.stdout.write(`ERROR ${String(e && e.stack ? e.stack : e).replace(/\n/g, " | ")}\n`);
  process.exit(1);
});
