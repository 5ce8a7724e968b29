// The VS Code client of `stlc lsp`: starts the language server over stdio for
// `.task` files. Plain JavaScript, so there is no build step: `npm install` then
// `npx @vscode/vsce package` (or copy the folder into ~/.vscode/extensions). See
// docs/editors.md.
"use strict";

const vscode = require("vscode");
const { LanguageClient, TransportKind } = require("vscode-languageclient/node");

/** @type {LanguageClient | undefined} */
let client;

function resolvePath(p) {
  const folder = vscode.workspace.workspaceFolders?.[0]?.uri.fsPath ?? "";
  return p.replace("${workspaceFolder}", folder);
}

function makeClient() {
  const config = vscode.workspace.getConfiguration("stlc");
  const command = resolvePath(config.get("server.path", "stlc"));
  const env = { ...process.env, ...config.get("server.extraEnv", {}) };
  // TransportKind.stdio makes the client append `--stdio`; `stlc lsp` accepts it.
  const run = { command, args: ["lsp"], transport: TransportKind.stdio, options: { env } };
  const serverOptions = { run, debug: run };
  const clientOptions = {
    documentSelector: [
      { scheme: "file", language: "stl-task" },
      { scheme: "untitled", language: "stl-task" },
    ],
    outputChannelName: "stlc language server",
  };
  return new LanguageClient("stlc", "stlc language server", serverOptions, clientOptions);
}

async function activate(context) {
  client = makeClient();
  context.subscriptions.push(
    vscode.commands.registerCommand("stlc.restartServer", async () => {
      if (client) {
        await client.stop();
      }
      client = makeClient();
      await client.start();
    }),
    vscode.workspace.onDidChangeConfiguration((e) => {
      if (e.affectsConfiguration("stlc.server")) {
        vscode.commands.executeCommand("stlc.restartServer");
      }
    })
  );
  await client.start();
}

async function deactivate() {
  if (client) {
    await client.stop();
  }
}

module.exports = { activate, deactivate };
