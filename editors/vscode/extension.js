// The VS Code client of `stlc lsp`: starts the language server over stdio for
// `.task` files. Plain JavaScript, so there is no build step: `npm ci` then
// `npm run package` builds the .vsix (or copy the folder into ~/.vscode/extensions). See
// docs/editors.md.
"use strict";

const vscode = require("vscode");
const fs = require("fs");
const { LanguageClient, TransportKind } = require("vscode-languageclient/node");
const { serverCommand } = require("./server-path");

/** @type {LanguageClient | undefined} */
let client;

function isExecutable(p) {
  try {
    fs.accessSync(p, fs.constants.X_OK);
    return fs.statSync(p).isFile();
  } catch {
    return false;
  }
}

function makeClient() {
  const config = vscode.workspace.getConfiguration("stlc");
  const folders = (vscode.workspace.workspaceFolders ?? []).map((f) => f.uri.fsPath);
  const command = serverCommand(config.get("server.path", ""), folders, isExecutable);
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
