// Decode every message of an MCAP recording with Foxglove's own readers (@mcap/core with
// @mcap/support's decompressors, @foxglove/rosmsg for the ros2msg schemas and
// @foxglove/rosmsg2-serialization for the CDR payloads), as Foxglove Studio does.
//
// usage: node read_mcap.mjs <recording.mcap> [topic,topic,...]
// stdout: one JSON line per message of the listed topics ({"topic", "log_time", "msg"}),
// then a last line {"counts": {topic: n}, "errors": [...]}. Exit status 1 on any error.
import { open } from "node:fs/promises";

import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { McapIndexedReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers } from "@mcap/support";

const [path, topicList = ""] = process.argv.slice(2);
const dump = new Set(topicList.split(",").filter(Boolean));
const handle = await open(path, "r");
const reader = await McapIndexedReader.Initialize({
  readable: new FileHandleReadable(handle),
  decompressHandlers: await loadDecompressHandlers(),
});
const readers = new Map();
for (const [id, channel] of reader.channelsById) {
  const schema = reader.schemasById.get(channel.schemaId);
  if (schema.encoding !== "ros2msg" || channel.messageEncoding !== "cdr") {
    throw new Error(`${channel.topic}: ${schema.encoding}/${channel.messageEncoding}`);
  }
  const text = new TextDecoder().decode(schema.data);
  readers.set(id, new MessageReader(parse(text, { ros2: true })));
}
const plain = (_key, value) =>
  typeof value === "bigint" ? Number(value) : ArrayBuffer.isView(value) ? Array.from(value) : value;
const counts = {};
const errors = [];
for await (const message of reader.readMessages()) {
  const topic = reader.channelsById.get(message.channelId).topic;
  counts[topic] = (counts[topic] ?? 0) + 1;
  let msg;
  try {
    msg = readers.get(message.channelId).readMessage(message.data);
  } catch (error) {
    errors.push(`${topic} at ${message.logTime}: ${error}`);
    continue;
  }
  if (dump.has(topic)) {
    process.stdout.write(
      JSON.stringify({ topic, log_time: Number(message.logTime), msg }, plain) + "\n",
    );
  }
}
await handle.close();
process.stdout.write(JSON.stringify({ counts, errors }) + "\n");
// not process.exit(): it would cut off what is still queued for a piped stdout
process.exitCode = errors.length ? 1 : 0;
