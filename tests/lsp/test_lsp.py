"""End-to-end tests of `stlc lsp` with a real LSP client (pytest-lsp), impersonating
VS Code and Neovim with their recorded client capabilities.

The server under test is `.venv/bin/stlc` (what `make test` installs); set `STLC` to test
another binary.
"""

from __future__ import annotations

import asyncio
import json
import os
import pathlib
import subprocess

import pytest
import pytest_lsp
from lsprotocol import types
from pytest_lsp import ClientServerConfig, LanguageClient, client_capabilities

ROOT = pathlib.Path(__file__).resolve().parents[2]
STLC = os.environ.get("STLC", str(ROOT / ".venv" / "bin" / "stlc"))
FIXTURES = ROOT / "tests" / "fixtures" / "diagnostics"


@pytest_lsp.fixture(
    params=["visual-studio-code", "neovim"],
    config=ClientServerConfig(server_command=[STLC, "lsp"]),
)
async def client(request, lsp_client: LanguageClient):
    params = types.InitializeParams(
        capabilities=client_capabilities(request.param),
        root_uri=ROOT.as_uri(),
    )
    result = await lsp_client.initialize_session(params)
    assert result.server_info is not None and result.server_info.name == "stlc"
    yield
    await lsp_client.shutdown_session()


async def diagnostics_for(client: LanguageClient, uri: str, pred, timeout: float = 10.0):
    """Waits until the diagnostics published for `uri` satisfy `pred`."""
    deadline = asyncio.get_running_loop().time() + timeout
    while True:
        diags = client.diagnostics.get(uri)
        if diags is not None and pred(diags):
            return diags
        assert asyncio.get_running_loop().time() < deadline, f"diagnostics for {uri}: {diags}"
        await asyncio.sleep(0.02)


def open_file(client: LanguageClient, path: pathlib.Path, text: str | None = None) -> str:
    uri = path.resolve().as_uri()
    client.text_document_did_open(
        types.DidOpenTextDocumentParams(
            text_document=types.TextDocumentItem(
                uri=uri,
                language_id="stl-task",
                version=1,
                text=path.read_text() if text is None else text,
            )
        )
    )
    return uri


def stlc_check_json(path: pathlib.Path) -> list[dict]:
    out = subprocess.run([STLC, "check", "--format", "json", str(path)], capture_output=True, text=True)
    return json.loads(out.stdout)["diagnostics"]


async def test_diagnostics_match_stlc_check(client: LanguageClient):
    for name in ["18_unknown_obs_field.task", "04_several_syntax_errors.task", "13_duplicate_spec.task"]:
        path = FIXTURES / name
        uri = open_file(client, path)
        diags = await diagnostics_for(client, uri, lambda d: len(d) > 0)
        want = stlc_check_json(path)
        assert [d.code for d in diags] == [w["code"] for w in want]
        assert [d.message.splitlines()[0] for d in diags] == [w["message"] for w in want]
        for d, w in zip(diags, want):
            assert d.source == "stlc"
            assert d.range.start.line == w["range"]["start"]["line"] - 1
            assert d.range.start.character == w["range"]["start"]["column"] - 1
            for label in w["labels"]:
                text = (
                    d.message
                    if not d.related_information
                    else "\n".join(r.message for r in d.related_information)
                )
                assert label["message"] in text
            for hint in w["hints"]:
                assert f"help: {hint}" in d.message


async def test_incremental_change_clears_and_reports(client: LanguageClient):
    path = FIXTURES / "18_unknown_obs_field.task"
    text = path.read_text()
    uri = open_file(client, path)
    diags = await diagnostics_for(client, uri, lambda d: len(d) > 0)
    assert diags[0].code == "E0023"
    # Fix `hinge_qpoz` with a one-character range edit.
    line_no, line = next((i, ln) for i, ln in enumerate(text.splitlines()) if "hinge_qpoz" in ln)
    col = line.index("hinge_qpoz") + len("hinge_qpo")
    client.text_document_did_change(
        types.DidChangeTextDocumentParams(
            text_document=types.VersionedTextDocumentIdentifier(uri=uri, version=2),
            content_changes=[
                types.TextDocumentContentChangePartial(
                    range=types.Range(
                        start=types.Position(line=line_no, character=col),
                        end=types.Position(line=line_no, character=col + 1),
                    ),
                    text="s",
                )
            ],
        )
    )
    diags = await diagnostics_for(client, uri, lambda d: all(x.code != "E0023" for x in d))
    assert all(d.severity != types.DiagnosticSeverity.Error for d in diags)
    # Break it again with a full-text change.
    client.text_document_did_change(
        types.DidChangeTextDocumentParams(
            text_document=types.VersionedTextDocumentIdentifier(uri=uri, version=3),
            content_changes=[types.TextDocumentContentChangeWholeDocument(text="task t {")],
        )
    )
    diags = await diagnostics_for(client, uri, lambda d: any(x.code == "E0004" for x in d))


async def test_hover_signal_spec_and_key(client: LanguageClient):
    path = ROOT / "tasks" / "panda_reach.task"
    text = path.read_text()
    uri = open_file(client, path)
    await diagnostics_for(client, uri, lambda d: True)
    lines = text.splitlines()

    def position(needle: str, delta: int = 0) -> types.Position:
        for i, ln in enumerate(lines):
            if needle in ln and not ln.lstrip().startswith("//"):
                return types.Position(line=i, character=ln.index(needle) + delta)
        raise AssertionError(needle)

    def value(h: types.Hover | None) -> str:
        assert h is not None
        c = h.contents
        return c.value if isinstance(c, types.MarkupContent) else str(c)

    async def hover(pos: types.Position) -> str:
        return value(
            await client.text_document_hover_async(
                types.HoverParams(text_document=types.TextDocumentIdentifier(uri=uri), position=pos)
            )
        )

    h = await hover(position("(d <= 0.2)", 1))
    assert "signal d: scalar = norm(obs.achieved_goal - obs.desired_goal)" in h
    assert "desired_goal" in h and "Target position" in h
    h = await hover(position("spec quick", 5))
    assert "always (first_time(d <= 0.2) <= 50)" in h
    assert "checked (intervals in samples)" in h
    h = await hover(position("gamma"))
    assert "Discount factor" in h and "(0, 1]" in h


async def test_completion_of_observation_fields(client: LanguageClient):
    path = ROOT / "tasks" / "panda_reach.task"
    text = path.read_text().replace("  demos {", "  signal e: vec3 = obs.\n  demos {")
    uri = open_file(client, path, text)
    await diagnostics_for(client, uri, lambda d: True)
    line = next(i for i, ln in enumerate(text.splitlines()) if "= obs.\n" in ln + "\n")
    character = len(text.splitlines()[line])
    result = await client.text_document_completion_async(
        types.CompletionParams(
            text_document=types.TextDocumentIdentifier(uri=uri),
            position=types.Position(line=line, character=character),
        )
    )
    items = result.items if isinstance(result, types.CompletionList) else result
    labels = {i.label for i in items}
    assert {"achieved_goal", "desired_goal", "ee_pos", "ee_vel"} <= labels


async def test_definition_references_and_symbols(client: LanguageClient):
    path = ROOT / "tasks" / "door.task"
    text = path.read_text()
    uri = open_file(client, path)
    await diagnostics_for(client, uri, lambda d: True)
    lines = text.splitlines()
    use_line = next(i for i, ln in enumerate(lines) if "norm(to_handle)" in ln)
    use = types.Position(line=use_line, character=lines[use_line].index("to_handle"))
    result = await client.text_document_definition_async(
        types.DefinitionParams(text_document=types.TextDocumentIdentifier(uri=uri), position=use)
    )
    loc = result if isinstance(result, types.Location) else result[0]
    decl_line = next(i for i, ln in enumerate(lines) if "signal to_handle" in ln)
    assert loc.range.start.line == decl_line
    refs = await client.text_document_references_async(
        types.ReferenceParams(
            text_document=types.TextDocumentIdentifier(uri=uri),
            position=use,
            context=types.ReferenceContext(include_declaration=True),
        )
    )
    assert len(refs) == 2
    symbols = await client.text_document_document_symbol_async(
        types.DocumentSymbolParams(text_document=types.TextDocumentIdentifier(uri=uri))
    )
    names = set()
    for s in symbols:
        names.add(s.name)
        for c in getattr(s, "children", None) or []:
            names.add(c.name)
    assert {"door", "hinge", "to_handle", "open", "reach", "learn"} <= names


async def test_formatting_matches_stlc_fmt(client: LanguageClient):
    path = ROOT / "tasks" / "frozenlake4x4.task"
    text = path.read_text()
    uri = open_file(client, path)
    await diagnostics_for(client, uri, lambda d: True)
    edits = await client.text_document_formatting_async(
        types.DocumentFormattingParams(
            text_document=types.TextDocumentIdentifier(uri=uri),
            options=types.FormattingOptions(tab_size=2, insert_spaces=True),
        )
    )
    want = subprocess.run([STLC, "fmt", "-"], input=text, capture_output=True, text=True).stdout
    lines = text.splitlines(keepends=True)

    def offset(p: types.Position) -> int:
        return sum(len(ln) for ln in lines[: p.line]) + p.character

    out = text
    for e in sorted(edits or [], key=lambda e: offset(e.range.start), reverse=True):
        out = out[: offset(e.range.start)] + e.new_text + out[offset(e.range.end) :]
    assert out == want


async def test_unknown_method_is_an_error_not_a_crash(client: LanguageClient):
    # pygls maps the JSON-RPC error to its own exception type; any error reply will do.
    with pytest.raises(Exception):  # noqa: B017
        await client.protocol.send_request_async("stlc/noSuchMethod", {})
    # Still serving.
    path = FIXTURES / "20_unknown_signal.task"
    uri = open_file(client, path)
    diags = await diagnostics_for(client, uri, lambda d: len(d) > 0)
    assert diags[0].code == "E0024"


async def test_did_you_mean_quick_fix_edits_the_name(client: LanguageClient):
    path = FIXTURES / "18_unknown_obs_field.task"
    text = path.read_text()
    uri = open_file(client, path)
    diags = await diagnostics_for(client, uri, lambda d: len(d) > 0)
    diag = next(d for d in diags if d.code == "E0023")
    actions = await client.text_document_code_action_async(
        types.CodeActionParams(
            text_document=types.TextDocumentIdentifier(uri=uri),
            range=diag.range,
            context=types.CodeActionContext(diagnostics=[diag]),
        )
    )
    assert actions is not None and len(actions) == 1
    action = actions[0]
    assert isinstance(action, types.CodeAction)
    assert action.kind == types.CodeActionKind.QuickFix
    assert action.title == "Replace `hinge_qpoz` with `hinge_qpos`"
    assert action.edit is not None and action.edit.changes is not None
    (edit,) = action.edit.changes[uri]
    lines = text.splitlines(keepends=True)
    assert edit.range.start.line == edit.range.end.line
    line = lines[edit.range.start.line]
    assert line[edit.range.start.character : edit.range.end.character] == "hinge_qpoz"
    assert edit.new_text == "hinge_qpos"
