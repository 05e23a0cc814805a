// Reads an MCAP file with the independent @mcap/core readers (indexed and stream) and prints what they see,
// one line per item, for tests/mcap/test_mcap_conformance.cpp to compare with what pbd::mcap wrote.
//   node check_mcap.js FILE [TOPIC START END]   (the optional filter is applied by the indexed reader)
"use strict";
const fs = require("node:fs");
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
const { FileHandleReadable } = require("@mcap/nodejs");
const zstd = require("@foxglove/wasm-zstd");
const lz4mod = require("@foxglove/wasm-lz4");
const lz4 = lz4mod.default || lz4mod;

const hex = (u8) => Buffer.from(u8.buffer, u8.byteOffset, u8.byteLength).toString("hex");

async function main() {
  const [file, topic, start, end] = process.argv.slice(2);
  await zstd.isLoaded;
  await lz4.isLoaded;
  const decompressHandlers = {
    zstd: (buf, size) => zstd.decompress(buf, Number(size)),
    lz4: (buf, size) => lz4(buf, Number(size)),
  };
  const out = [];
  const handle = await fs.promises.open(file, "r");
  try {
    const reader = await McapIndexedReader.Initialize({ readable: new FileHandleReadable(handle), decompressHandlers });
    const st = reader.statistics;
    out.push(`STATS ${st ? st.messageCount : -1} ${st ? st.chunkCount : -1} ${reader.channelsById.size} ${reader.schemasById.size} ${reader.chunkIndexes.length}`);
    const line = (kind, m, ch) => `${kind} ${ch.topic} ${m.sequence} ${m.logTime} ${m.publishTime} ${hex(m.data) || "-"}`;
    for await (const m of reader.readMessages({ validateCrcs: true })) out.push(line("INDEXED", m, reader.channelsById.get(m.channelId)));
    if (topic) {
      const args = { topics: [topic], startTime: BigInt(start), endTime: BigInt(end), validateCrcs: true };
      for await (const m of reader.readMessages(args)) out.push(line("FILTER", m, reader.channelsById.get(m.channelId)));
    }
    for await (const a of reader.readAttachments({ validateCrcs: true })) out.push(`ATTACHMENT ${a.name} ${a.mediaType} ${a.logTime} ${hex(a.data) || "-"}`);
    for await (const md of reader.readMetadata()) out.push(`METADATA ${md.name} ${[...md.metadata].map(([k, v]) => `${k}=${v}`).join(";")}`);
    for (const ch of reader.channelsById.values()) {
      const sc = reader.schemasById.get(ch.schemaId);
      out.push(`CHANNEL ${ch.id} ${ch.topic} ${ch.messageEncoding} ${sc ? sc.name : "-"} ${sc ? sc.encoding : "-"} ${sc ? hex(sc.data) || "-" : "-"}`);
    }
  } finally {
    await handle.close();
  }
  const sr = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  sr.append(fs.readFileSync(file));
  const channels = new Map();
  let rec;
  while ((rec = sr.nextRecord()) !== undefined) {
    if (rec.type === "Channel") channels.set(rec.id, rec);
    if (rec.type === "Message") {
      const ch = channels.get(rec.channelId);
      out.push(`STREAM ${ch ? ch.topic : "?"} ${rec.sequence} ${rec.logTime} ${rec.publishTime} ${hex(rec.data) || "-"}`);
    }
  }
  out.push(`DONE ${sr.done()}`);
  process.stdout.write(out.join("\n") + "\n");
}

main().catch((e) => {
  process.stdout.write(`ERROR ${String(e && e.stack ? e.stack : e).replace(/\n/g, " | ")}\n`);
  process.exit(1);
});
