// Which `stlc` the client starts, without VS Code (so `npm test` can check it): the
// `stlc.server.path` setting when it is set, else the `.venv` of a workspace folder (where
// `make quickstart` and `pip install ./python` put the command), else `stlc` on PATH.
"use strict";

const path = require("path");

/**
 * @param {string | undefined} configured the `stlc.server.path` setting ("" when unset)
 * @param {string[]} folders the workspace folders' paths, in order
 * @param {(p: string) => boolean} isExecutable
 * @param {string} platform `process.platform`
 * @returns {string} the command to run
 */
function serverCommand(configured, folders, isExecutable, platform = process.platform) {
  if (configured) {
    return configured.replace(/\$\{workspaceFolder\}/g, folders[0] ?? "");
  }
  const rel = platform === "win32" ? [".venv", "Scripts", "stlc.exe"] : [".venv", "bin", "stlc"];
  for (const folder of folders) {
    const candidate = path.join(folder, ...rel);
    if (isExecutable(candidate)) {
      return candidate;
    }
  }
  return "stlc";
}

module.exports = { serverCommand };
