// A Foxglove WebSocket client (Foxglove's own @foxglove/ws-protocol, protobufjs to decode) against services/viz.
// usage: node foxglove_client.js ws://host:port topic[,topic...] count timeout_ms
// Prints one JSON line per decoded message {"topic", "schema", "message"}, then {"done": true, "channels": [...]}.
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");
const protobuf = require("protobufjs");
require("protobufjs/ext/descriptor");

const [url, topicsArg, countArg, timeoutArg] = process.argv.slice(2);
const wanted = new Set(topicsArg.split(","));
let remaining = Number(countArg);
const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL, "foxglove.sdk.v1"]) });
const bySub = new Map();
const seen = [];

function decoderOf(channel) {
  if (channel.encoding === "json") return (bytes) => JSON.parse(Buffer.from(bytes).toString("utf8"));
  if (channel.encoding !== "protobuf") throw new Error(`unexpected encoding ${channel.encoding}`);
  const set = protobuf.Root.fromDescriptor(
    protobuf.descriptor.FileDescriptorSet.decode(Buffer.from(channel.schema, "base64")));
  const type = set.lookupType(channel.schemaName);
  return (bytes) => type.toObject(type.decode(bytes), { longs: Number, defaults: false });
}

function finish(code) {
  console.log(JSON.stringify({ done: true, channels: seen }));
  client.close();
  process.exit(code);
}

client.on("advertise", (channels) => {
  for (const ch of channels) {
    seen.push({ topic: ch.topic, schemaName: ch.schemaName, encoding: ch.encoding });
    if (wanted.has(ch.topic)) bySub.set(client.subscribe(ch.id), { ch, decode: decoderOf(ch) });
  }
});
client.on("message", ({ subscriptionId, data }) => {
  const sub = bySub.get(subscriptionId);
  if (!sub) return;
  const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
  console.log(JSON.stringify({ topic: sub.ch.topic, schema: sub.ch.schemaName, message: sub.decode(bytes) }));
  if (--remaining <= 0) finish(0);
});
client.on("error", (err) => { console.error(String(err)); finish(2); });
setTimeout(() => finish(remaining <= 0 ? 0 : 1), Number(timeoutArg));
