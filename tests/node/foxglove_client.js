// A Foxglove WebSocket client (Foxglove's own @foxglove/ws-protocol, protobufjs to decode) against services/viz.
// usage: node foxglove_client.js ws://host:port topic[,topic...] count timeout_ms
// Subscribes to the topics; ends once each has brought `count` messages (exit 0) or at the timeout (exit 1).
// Prints {"serverInfo"}, one JSON line per decoded message {"topic", "schema", "message"} (bytes as base64),
// then {"done": true, "channels": [...]}.
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");
const protobuf = require("protobufjs");
require("protobufjs/ext/descriptor");

const [url, topicsArg, countArg, timeoutArg] = process.argv.slice(2);
const wanted = new Set(topicsArg.split(","));
const count = Number(countArg);
const got = new Map([...wanted].map((t) => [t, 0]));
const complete = () => [...got.values()].every((n) => n >= count);
// the SDK server names the protocol foxglove.sdk.v1, the client library foxglove.websocket.v1: offer both
const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL, "foxglove.sdk.v1"]) });
const bySub = new Map();
const seen = [];

function decoderOf(channel) {
  if (channel.encoding === "json") return (bytes) => JSON.parse(Buffer.from(bytes).toString("utf8"));
  if (channel.encoding !== "protobuf") throw new Error(`unexpected encoding ${channel.encoding}`);
  const set = protobuf.Root.fromDescriptor(
    protobuf.descriptor.FileDescriptorSet.decode(Buffer.from(channel.schema, "base64")));
  const type = set.lookupType(channel.schemaName);
  return (bytes) => type.toObject(type.decode(bytes), { longs: Number, bytes: String, defaults: false });
}

function finish(code) {
  console.log(JSON.stringify({ done: true, channels: seen }));
  client.close();
  process.exit(code);
}

client.on("serverInfo", (info) => console.log(JSON.stringify({ serverInfo: info })));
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
  got.set(sub.ch.topic, got.get(sub.ch.topic) + 1);
  if (complete()) finish(0);
});
client.on("error", (err) => { console.error(String(err)); finish(2); });
setTimeout(() => finish(complete() ? 0 : 1), Number(timeoutArg));
