"""The VS Code extension in editors/vscode: its manifest, language configuration and
TextMate grammar are consistent, and the grammar's patterns compile and highlight a
task. (VS Code itself is not available in CI; the grammar was also checked with
vscode-textmate and vscode-oniguruma, see docs/editors.md.)"""

from __future__ import annotations

import json
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[2]
VSCODE = ROOT / "editors" / "vscode"


def load(name: str):
    return json.loads((VSCODE / name).read_text())


def test_manifest_contributes_the_language_and_grammar():
    pkg = load("package.json")
    (lang,) = pkg["contributes"]["languages"]
    assert lang["id"] == "stl-task" and ".task" in lang["extensions"]
    assert (VSCODE / lang["configuration"]).is_file()
    (grammar,) = pkg["contributes"]["grammars"]
    assert grammar["language"] == "stl-task"
    tm = json.loads((VSCODE / grammar["path"]).read_text())
    assert tm["scopeName"] == grammar["scopeName"]
    assert (VSCODE / pkg["main"]).is_file()
    assert "vscode-languageclient" in pkg["dependencies"]
    main = (VSCODE / pkg["main"]).read_text()
    assert '"lsp"' in main, "the client starts `stlc lsp`"


def test_language_configuration():
    conf = load("language-configuration.json")
    assert conf["comments"]["lineComment"] == "//"
    assert ["{", "}"] in conf["brackets"] and ["(", ")"] in conf["brackets"]
    re.compile(conf["wordPattern"])


def patterns(tm: dict):
    def walk(rule):
        for key in ("match", "begin", "end"):
            if key in rule:
                yield rule
                break
        for sub in rule.get("patterns", []):
            yield from walk(sub)

    for rule in tm["repository"].values():
        yield from walk(rule)


def scopes_of(line: str) -> dict[str, str]:
    """A tiny TextMate-like tokeniser: at each position the first top-level pattern that
    matches wins (enough for this single-line grammar)."""
    tm = load("syntaxes/stl-task.tmLanguage.json")
    order = [p["include"].lstrip("#") for p in tm["patterns"]]
    rules = [(name, r) for name in order for r in patterns({"repository": {name: tm["repository"][name]}})]
    out: dict[str, str] = {}
    i = 0
    while i < len(line):
        for _, r in rules:
            m = re.compile(r["match"]).match(line, i)
            if m and m.end() > i:
                if "name" in r:
                    out.setdefault(m.group(0), r["name"])
                for k, cap in r.get("captures", {}).items():
                    if m.group(int(k)):
                        out.setdefault(m.group(int(k)), cap["name"])
                i = m.end()
                break
        else:
            i += 1
    return out


def test_grammar_patterns_compile_and_highlight():
    tm = load("syntaxes/stl-task.tmLanguage.json")
    for rule in patterns(tm):
        re.compile(rule["match"])
    s = scopes_of("  spec quick = always[0, 2.5s] (first_time(d <= 0.2) <= 50) // G(t ≤ 50)")
    assert s["spec"].startswith("storage.type")
    assert s["quick"].startswith("entity.name.function")
    assert s["always"].startswith("keyword.control.temporal")
    assert s["2.5s"].startswith("constant.numeric.duration")
    assert s["first_time"].startswith("support.function")
    assert s["// G(t ≤ 50)"].startswith("comment.line")
    s = scopes_of("  signal d: vec3 = obs.achieved_goal")
    assert s["vec3"].startswith("support.type")
    assert s["obs"].startswith("variable.language")
    assert s["achieved_goal"].startswith("variable.other.member")
    s = scopes_of("  learn { algo = sac, gamma = 0.95 }")
    assert s["learn"].startswith("keyword.other")
    assert s["gamma"].startswith("variable.other.property")
