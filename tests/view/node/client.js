// A Foxglove WebSocket client for pbd view's tests: @foxglove/ws-protocol's FoxgloveClient (what Foxglove
// Studio's connection uses) over the `ws` package, decoding `cdr` channels with Foxglove's omgidl decoder
// (@foxglove/omgidl-parser + @foxglove/omgidl-serialization) and `json` channels with JSON.parse.
// Prints one JSON object per line:
//   {"event":"serverInfo", ...}            {"event":"advertise","channels":[{id,topic,encoding,schemaName,schemaEncoding}]}
//   {"event":"status","level":L,"message":M}
//   {"event":"message","topic":T,"timestamp":"ns","decoded":{...}}   (the first --print N per topic; then counts only)
//   {"event":"done","received":{topic:n},"failed":{topic:n}}
//   node client.js URL --topic T [--topic T ...] [--count N] [--print N] [--all T] [--timeout S] [--settle S] [--idle S]
// Subscribes to each --topic as soon as it is advertised; ends when every topic received N messages and then
// S more seconds passed (--settle, default 0) or, with --idle S, once no message came for S seconds; at the
// timeout it ends with exit code 3. --all T prints every message of topic T (not only the first N).
"use strict";
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const { WebSocket } = require("ws");
const { parseIDL } = require("@foxglove/omgidl-parser");
const { MessageReader } = require("@foxglove/omgidl-serialization");

const json = (v) =>
  JSON.stringify(v, (k, x) => (typeof x === "bigint" ? x.toString() : ArrayBuffer.isView(x) ? Array.from(x) : x));
const out = (o) => process.stdout.write(json(o) + "\n");

const args = process.argv.slice(2);
const url = args[0];
const topics = [];
let count = 10, print = 3, timeout = 30, settle = 0, idle = 0;
const printAll = new Set();
for (let i = 1; i < args.length; i++) {
  if (args[i] === "--topic") topics.push(args[++i]);
  else if (args[i] === "--count") count = Number(args[++i]);
  else if (args[i] === "--print") print = Number(args[++i]);
  else if (args[i] === "--timeout") timeout = Number(args[++i]);
  else if (args[i] === "--settle") settle = Number(args[++i]);
  else if (args[i] === "--idle") idle = Number(args[++i]);
  else if (args[i] === "--all") printAll.add(args[++i]);
}

const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
const subs = new Map();       // subscription id -> {topic, decode}
const received = {}, failed = {};
for (const t of topics) { received[t] = 0; failed[t] = 0; }
let finished = false, settling = false, idleTimer;

function finish(code) {
  if (finished) return;
  finished = true;
  out({ event: "done", received, failed });
  client.close();
  setTimeout(() => process.exit(code), 50);
}
const timer = setTimeout(() => finish(3), timeout * 1000);

client.on("serverInfo", (info) => out({ event: "serverInfo", name: info.name, capabilities: info.capabilities, metadata: info.metadata }));
client.on("status", (s) => out({ event: "status", level: s.level, message: s.message }));
client.on("error", (e) => out({ event: "error", message: String(e && e.message ? e.message : e) }));
client.on("close", () => { if (!finished) { out({ event: "closed" }); finish(4); } });
client.on("advertise", (channels) => {
  out({ event: "advertise", channels: channels.map((c) => ({ id: c.id, topic: c.topic, encoding: c.encoding, schemaName: c.schemaName, schemaEncoding: c.schemaEncoding })) });
  for (const c of channels) {
    if (!topics.includes(c.topic)) continue;
    let decode;
    try {
      if (c.encoding === "cdr" && c.schemaEncoding === "omgidl") {
        const reader = new MessageReader(c.schemaName, parseIDL(c.schema));
        decode = (data) => reader.readMessage(data);
      } else if (c.encoding === "json") {
        const td = new TextDecoder();
        decode = (data) => JSON.parse(td.decode(data));
      } else {
        throw new Error(`encoding ${c.encoding} / ${c.schemaEncoding} not handled`);
      }
    } catch (e) {
      out({ event: "schemaError", topic: c.topic, message: String(e && e.message ? e.message : e).replace(/\n/g, " | ") });
      continue;
    }
    const id = client.subscribe(c.id);
    subs.set(id, { topic: c.topic, decode });
    out({ event: "subscribed", topic: c.topic, channel: c.id, subscription: id });
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const s = subs.get(subscriptionId);
  if (!s) return;
  const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
  try {
    const v = s.decode(bytes);
    received[s.topic]++;
    if (received[s.topic] <= print || printAll.has(s.topic)) out({ event: "message", topic: s.topic, timestamp, decoded: v });
  } catch (e) {
    failed[s.topic]++;
    if (failed[s.topic] <= 3) out({ event: "decodeError", topic: s.topic, message: String(e && e.message ? e.message : e).replace(/\n/g, " | ") });
  }
  if (!settling && topics.length && topics.every((t) => received[t] >= count)) {
    settling = true;
    if (idle <= 0) {
      clearTimeout(timer);
      setTimeout(() => finish(0), settle * 1000);
    }
  }
  if (settling && idle > 0) {
    if (idleTimer) clearTimeout(idleTimer);
    idleTimer = setTimeout(() => { clearTimeout(timer); finish(0); }, idle * 1000);
  }
});
