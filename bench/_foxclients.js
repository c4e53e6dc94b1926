// N Foxglove WebSocket clients in one process, as people watching the cell in Foxglove would:
// bench/realtime.py --scenario foxglove.
//   NODE_PATH=<node_modules> node bench/_foxclients.js ws://host:port N out.json
// Each client (Foxglove's @foxglove/ws-protocol) subscribes to every channel the server advertises and counts the
// messages and bytes per topic; /process/state messages are decoded and kept as [monotonic s, state] (Node's hrtime
// is CLOCK_MONOTONIC, Python's time.monotonic's clock). Prints "ready" once every client has subscribed; on SIGTERM
// writes {"clients": [{"states": [...], "topics": {topic: [count, bytes]}}], "errors": [...]} and exits.
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");
const fs = require("fs");

const [url, nArg, out] = process.argv.slice(2);
const clients = [];
const errors = [];
let subscribed = 0;
const now = () => Number(process.hrtime.bigint()) / 1e9;

for (let i = 0; i < Number(nArg); i++) {
  const record = { states: [], topics: {} };
  const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL, "foxglove.sdk.v1"]) });
  const bySub = new Map();
  let first = true;
  client.on("advertise", (channels) => {
    for (const ch of channels) bySub.set(client.subscribe(ch.id), ch);
    if (first) {
      first = false;
      if (++subscribed === Number(nArg)) console.log("ready");
    }
  });
  client.on("message", ({ subscriptionId, data }) => {
    const ch = bySub.get(subscriptionId);
    if (!ch) return;
    const t = (record.topics[ch.topic] ??= [0, 0]);
    t[0] += 1;
    t[1] += data.byteLength;
    if (ch.topic === "/process/state") {
      const msg = JSON.parse(Buffer.from(data.buffer, data.byteOffset, data.byteLength).toString("utf8"));
      record.states.push([now(), msg.state]);
    }
  });
  client.on("error", (err) => errors.push(String(err)));
  clients.push({ client, record });
}

process.on("SIGTERM", () => {
  fs.writeFileSync(out, JSON.stringify({ clients: clients.map((c) => c.record), errors }));
  for (const c of clients) c.client.close();
  process.exit(0);
});
