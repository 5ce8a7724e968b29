// `npm test`: which `stlc` the client starts, and that the packaged LICENSE is the project's.
"use strict";

const assert = require("node:assert");
const fs = require("node:fs");
const os = require("node:os");
const path = require("node:path");
const test = require("node:test");
const { serverCommand } = require("../server-path");

function isExecutable(p) {
  try {
    fs.accessSync(p, fs.constants.X_OK);
    return fs.statSync(p).isFile();
  } catch {
    return false;
  }
}

test("the workspace's .venv/bin/stlc comes before PATH", () => {
  const a = fs.mkdtempSync(path.join(os.tmpdir(), "stlc-a-"));
  const b = fs.mkdtempSync(path.join(os.tmpdir(), "stlc-b-"));
  assert.strictEqual(serverCommand("", [a, b], isExecutable, "linux"), "stlc");
  fs.mkdirSync(path.join(b, ".venv", "bin"), { recursive: true });
  const stlc = path.join(b, ".venv", "bin", "stlc");
  fs.writeFileSync(stlc, "#!/bin/sh\n", { mode: 0o644 });
  // Not executable: not a command.
  assert.strictEqual(serverCommand("", [a, b], isExecutable, "linux"), "stlc");
  fs.chmodSync(stlc, 0o755);
  assert.strictEqual(serverCommand("", [a, b], isExecutable, "linux"), stlc);
  assert.strictEqual(serverCommand(undefined, [b], isExecutable, "linux"), stlc);
});

test("a set stlc.server.path wins, with ${workspaceFolder} expanded", () => {
  const always = () => true;
  assert.strictEqual(serverCommand("/opt/stlc", ["/w"], always, "linux"), "/opt/stlc");
  assert.strictEqual(
    serverCommand("${workspaceFolder}/build/stlc", ["/w", "/v"], always, "linux"),
    "/w/build/stlc"
  );
  assert.strictEqual(serverCommand("stlc", ["/w"], always, "linux"), "stlc");
});

test("on Windows the virtualenv's command is Scripts\\stlc.exe", () => {
  const seen = [];
  serverCommand("", ["C:\\w"], (p) => (seen.push(p), false), "win32");
  assert.deepStrictEqual(seen, [path.join("C:\\w", ".venv", "Scripts", "stlc.exe")]);
});

test("the packaged LICENSE is the project's", () => {
  const here = fs.readFileSync(path.join(__dirname, "..", "LICENSE"), "utf8");
  const root = fs.readFileSync(path.join(__dirname, "..", "..", "..", "LICENSE"), "utf8");
  assert.strictEqual(here, root);
});
