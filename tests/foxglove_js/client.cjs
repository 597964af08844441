// Foxglove's own client libraries against a Foxglove WebSocket server, for tests.
//
//   node client.cjs URL SUBPROTOCOL [TOPIC ...]
//
// Connects offering SUBPROTOCOL (@foxglove/ws-protocol's FoxgloveClient over the `ws`
// package), subscribes to each TOPIC once it is advertised, decodes its messages with
// @foxglove/rosmsg2-serialization from the advertised ros2msg schema (@foxglove/rosmsg), and
// writes one JSON object a line on stdout: {"op": "open", "protocol"}, "serverInfo",
// "advertise" (one a channel), "unadvertise", "message" {topic, logTime, message}, "time"
// {timestamp}, "error"; {"op": "refused", "status"} when the server answers the upgrade
// with another HTTP status. 64-bit integers are written as decimal strings, typed arrays
// as arrays, and non-finite floats as "Infinity", "-Infinity" or "NaN". Ends when stdin
// closes.
"use strict";

const { FoxgloveClient } = require("@foxglove/ws-protocol");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
const WebSocket = require("ws");

const [url, subprotocol, ...topics] = process.argv.slice(2);
const wanted = new Set(topics);

function plain(_key, value) {
  if (typeof value === "bigint") return value.toString();
  if (typeof value === "number" && !Number.isFinite(value)) return String(value);
  if (ArrayBuffer.isView(value)) return Array.from(value, (v) => plain("", v));
  return value;
}

function emit(record) {
  process.stdout.write(JSON.stringify(record, plain) + "\n");
}

const ws = new WebSocket(url, [subprotocol]);
ws.on("unexpected-response", (_request, response) => {
  emit({ op: "refused", status: response.statusCode });
  process.exit(0);
});
ws.on("open", () => emit({ op: "open", protocol: ws.protocol }));
ws.on("close", () => process.exit(0));

const client = new FoxgloveClient({ ws });
const subscriptions = new Map(); // subscription id: {topic, reader}

client.on("error", (error) => emit({ op: "error", message: String(error) }));
client.on("serverInfo", (info) => emit(info));
client.on("advertise", (channels) => {
  for (const channel of channels) {
    emit({ op: "advertise", ...channel });
    if (!wanted.has(channel.topic)) continue;
    const reader = new MessageReader(parse(channel.schema, { ros2: true }));
    subscriptions.set(client.subscribe(channel.id), { topic: channel.topic, reader });
  }
});
client.on("unadvertise", (ids) => emit({ op: "unadvertise", channelIds: ids }));
client.on("time", (time) => emit({ op: "time", timestamp: time.timestamp }));
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const sub = subscriptions.get(subscriptionId);
  emit({ op: "message", topic: sub.topic, logTime: timestamp,
         message: sub.reader.readMessage(data) });
});

process.stdin.on("end", () => { ws.close(); process.exit(0); });
process.stdin.resume();
