//! The language server in process, over `Connection::memory()`: diagnostics (the same as
//! `stlc check`), full and incremental sync, hovers, completion, navigation, the outline,
//! formatting, protocol errors, shutdown and exit, and a stream of random edits.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use lsp_server::{Connection, Message, Notification, Request, RequestId, ResponseError};
use serde_json::{json, Value};
use stlc_lsp::{serve, Exit};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn uri_of(path: &Path) -> String {
    let abs = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    format!("file://{}", abs.display()).replace(' ', "%20")
}

const TIMEOUT: Duration = Duration::from_secs(20);

fn vscode_like() -> Value {
    json!({
        "textDocument": {
            "publishDiagnostics": { "relatedInformation": true },
            "completion": { "completionItem": { "snippetSupport": true } },
            "documentSymbol": { "hierarchicalDocumentSymbolSupport": true },
            "hover": { "contentFormat": ["markdown", "plaintext"] }
        }
    })
}

/// A response, split into result and error.
#[derive(Debug)]
struct Reply {
    result: Option<Value>,
    error: Option<ResponseError>,
}

struct Client {
    conn: Connection,
    server: Option<JoinHandle<Exit>>,
    next_id: i32,
    notifications: VecDeque<Notification>,
    /// What the server advertised in its answer to `initialize`.
    capabilities: Value,
}

impl Client {
    fn start_uninitialised() -> Client {
        let (server, client) = Connection::memory();
        let handle = std::thread::spawn(move || serve(&server).expect("protocol error"));
        Client {
            conn: client,
            server: Some(handle),
            next_id: 0,
            notifications: VecDeque::new(),
            capabilities: Value::Null,
        }
    }

    fn start(caps: Value) -> Client {
        let mut c = Client::start_uninitialised();
        let r = c.request(
            "initialize",
            json!({ "processId": null, "rootUri": null, "capabilities": caps }),
        );
        assert!(r.error.is_none(), "{r:?}");
        let result = r.result.unwrap();
        assert_eq!(result["capabilities"]["textDocumentSync"]["change"], 2);
        assert_eq!(result["capabilities"]["positionEncoding"], "utf-16");
        c.capabilities = result["capabilities"].clone();
        c.notify("initialized", json!({}));
        c
    }

    fn send(&self, m: Message) {
        self.conn.sender.send(m).expect("server alive");
    }

    fn notify(&self, method: &str, params: Value) {
        self.send(Message::Notification(Notification::new(
            method.into(),
            params,
        )));
    }

    fn recv(&mut self) -> Message {
        self.conn
            .receiver
            .recv_timeout(TIMEOUT)
            .expect("the server answers in time")
    }

    fn request(&mut self, method: &str, params: Value) -> Reply {
        self.next_id += 1;
        let id = RequestId::from(self.next_id);
        self.send(Message::Request(Request::new(
            id.clone(),
            method.into(),
            params,
        )));
        loop {
            match self.recv() {
                Message::Response(r) if r.id == id => {
                    return match r.response_result {
                        Ok(v) => Reply {
                            result: Some(v),
                            error: None,
                        },
                        Err(e) => Reply {
                            result: None,
                            error: Some(e),
                        },
                    }
                }
                Message::Response(r) => panic!("unexpected response {r:?}"),
                Message::Notification(n) => self.notifications.push_back(n),
                Message::Request(r) => panic!("unexpected request from the server {r:?}"),
            }
        }
    }

    fn result(&mut self, method: &str, params: Value) -> Value {
        let r = self.request(method, params);
        assert!(r.error.is_none(), "{method}: {:?}", r.error);
        r.result.unwrap_or(Value::Null)
    }

    /// The next diagnostics published for `uri` (with `version`, when given).
    fn diagnostics(&mut self, uri: &str, version: Option<i64>) -> Vec<Value> {
        let deadline = Instant::now() + TIMEOUT;
        loop {
            while let Some(n) = self.notifications.pop_front() {
                if n.method == "textDocument/publishDiagnostics"
                    && n.params["uri"] == uri
                    && version.is_none_or(|v| n.params["version"] == v)
                {
                    return n.params["diagnostics"]
                        .as_array()
                        .cloned()
                        .unwrap_or_default();
                }
            }
            assert!(Instant::now() < deadline, "no diagnostics for {uri}");
            match self.recv() {
                Message::Notification(n) => self.notifications.push_back(n),
                other => panic!("unexpected {other:?}"),
            }
        }
    }

    fn open(&mut self, uri: &str, text: &str) -> Vec<Value> {
        self.notify(
            "textDocument/didOpen",
            json!({ "textDocument": { "uri": uri, "languageId": "stl-task", "version": 1, "text": text } }),
        );
        self.diagnostics(uri, Some(1))
    }

    fn finish(mut self) -> Exit {
        let r = self.request("shutdown", Value::Null);
        assert!(r.error.is_none());
        assert_eq!(r.result, Some(Value::Null));
        self.notify("exit", Value::Null);
        self.server.take().unwrap().join().unwrap()
    }
}

/// LSP position of a byte offset, computed independently of the server.
fn position(text: &str, offset: usize) -> (u32, u32) {
    let before = &text[..offset];
    let line = before.matches('\n').count();
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    let col: usize = before[start..].chars().map(char::len_utf16).sum();
    (line as u32, col as u32)
}

fn pos(text: &str, offset: usize) -> Value {
    let (l, c) = position(text, offset);
    json!({ "line": l, "character": c })
}

fn at(uri: &str, text: &str, offset: usize) -> Value {
    json!({ "textDocument": { "uri": uri }, "position": pos(text, offset) })
}

fn range_of(v: &Value) -> ((u64, u64), (u64, u64)) {
    let p = |x: &Value| {
        (
            x["line"].as_u64().unwrap(),
            x["character"].as_u64().unwrap(),
        )
    };
    (p(&v["start"]), p(&v["end"]))
}

/// What `stlc check` reports, as (code, first line of the message, range).
/// (code, first line of the message, ((line, character), (line, character))).
type Seen = (String, String, ((u64, u64), (u64, u64)));

fn expected(text: &str, dir: Option<&Path>) -> Vec<Seen> {
    let out = stlc_compiler::check_source(text, dir);
    out.diagnostics
        .iter()
        .map(|d| {
            let s = position(text, (d.span.start as usize).min(text.len()));
            let e = position(text, (d.span.end as usize).min(text.len()));
            (
                d.code.as_str().to_string(),
                d.message.clone(),
                ((s.0 as u64, s.1 as u64), (e.0 as u64, e.1 as u64)),
            )
        })
        .collect()
}

fn got(diags: &[Value]) -> Vec<Seen> {
    diags
        .iter()
        .map(|d| {
            (
                d["code"].as_str().unwrap().to_string(),
                d["message"]
                    .as_str()
                    .unwrap()
                    .lines()
                    .next()
                    .unwrap()
                    .to_string(),
                range_of(&d["range"]),
            )
        })
        .collect()
}

fn fixtures() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(repo().join("tests/fixtures/diagnostics"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "task"))
        .collect();
    v.sort();
    v
}

#[test]
fn diagnostics_are_those_of_stlc_check() {
    let mut c = Client::start(vscode_like());
    let mut files = fixtures();
    // Only the task files: `tasks/demos/` holds generated demonstrations (`demos.path`).
    files.extend(
        std::fs::read_dir(repo().join("tasks"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "task")),
    );
    for path in files {
        let text = std::fs::read_to_string(&path).unwrap();
        let uri = uri_of(&path);
        let diags = c.open(&uri, &text);
        let dir = std::fs::canonicalize(&path).unwrap();
        assert_eq!(
            got(&diags),
            expected(&text, dir.parent()),
            "{}",
            path.display()
        );
        for d in &diags {
            assert_eq!(d["source"], "stlc");
            let sev = d["severity"].as_u64().unwrap();
            let code = d["code"].as_str().unwrap();
            assert_eq!(sev, if code.starts_with('W') { 2 } else { 1 }, "{code}");
        }
    }
    assert_eq!(c.finish(), Exit::Clean);
}

#[test]
fn message_has_label_notes_and_hints_and_related_information() {
    let mut c = Client::start(vscode_like());
    let path = repo().join("tests/fixtures/diagnostics/18_unknown_obs_field.task");
    let text = std::fs::read_to_string(&path).unwrap();
    let uri = uri_of(&path);
    let diags = c.open(&uri, &text);
    let m = diags[0]["message"].as_str().unwrap();
    assert!(
        m.starts_with("`Door` has no observation `hinge_qpoz`\nunknown observation"),
        "{m}"
    );
    assert!(m.contains("\nhelp: did you mean `hinge_qpos`?"), "{m}");

    let path = repo().join("tests/fixtures/diagnostics/13_duplicate_spec.task");
    let text = std::fs::read_to_string(&path).unwrap();
    let uri = uri_of(&path);
    let diags = c.open(&uri, &text);
    let d = diags.iter().find(|d| d["code"] == "E0013").unwrap();
    let rel = d["relatedInformation"].as_array().unwrap();
    assert_eq!(rel[0]["message"], "first declared here as a spec");
    assert_eq!(rel[0]["location"]["uri"], uri.as_str());
    assert_eq!(c.finish(), Exit::Clean);

    // A client without related information gets the secondary labels in the message.
    let mut c = Client::start(json!({}));
    let diags = c.open(&uri, &text);
    let d = diags.iter().find(|d| d["code"] == "E0013").unwrap();
    assert!(d.get("relatedInformation").is_none());
    assert!(d["message"]
        .as_str()
        .unwrap()
        .contains(": first declared here as a spec"));
    assert_eq!(c.finish(), Exit::Clean);
}

const TASK: &str = "// φ ≤ 𝄞: non-ASCII before the code\ntask t {\n  env panda_gym \"PandaReach-v3\" { reward_type = \"sparse\" }\n  signal d: scalar = norm(obs.achieved_goal - obs.desired_goal) // ‖·‖\n  spec reach = eventually[0, 2s] (d <= 0.2)\n  spec quick = reach && always (first_time(d <= 0.2) <= 50)\n  demos { source = expert, count = 5 }\n  reward { model = mlp[200, 200], range = 1.0 }\n  learn { algo = sac, her = true, timesteps = 2e5, gamma = 0.95 }\n}\n";

#[test]
fn full_and_incremental_sync() {
    let mut c = Client::start(vscode_like());
    let uri = "untitled:sync.task";
    assert!(c.open(uri, TASK).is_empty());
    // Incremental: `desired_goal` -> `desird_goal` (a range edit after non-ASCII text).
    let at = TASK.find("desired_goal").unwrap() + 5;
    c.notify(
        "textDocument/didChange",
        json!({ "textDocument": { "uri": uri, "version": 2 }, "contentChanges": [
            { "range": { "start": pos(TASK, at), "end": pos(TASK, at + 1) }, "text": "" }
        ] }),
    );
    let broken = TASK.replacen("desired_goal", "desird_goal", 1);
    let d = c.diagnostics(uri, Some(2));
    assert_eq!(got(&d), expected(&broken, None));
    assert_eq!(d[0]["code"], "E0023");
    // Several changes in one notification, applied in order.
    c.notify(
        "textDocument/didChange",
        json!({ "textDocument": { "uri": uri, "version": 3 }, "contentChanges": [
            { "range": { "start": pos(&broken, at), "end": pos(&broken, at) }, "text": "e" },
            { "range": { "start": pos(TASK, 0), "end": pos(TASK, 2) }, "text": "//" }
        ] }),
    );
    assert!(
        c.diagnostics(uri, Some(3)).is_empty(),
        "fixed: diagnostics cleared"
    );
    // Full sync.
    c.notify(
        "textDocument/didChange",
        json!({ "textDocument": { "uri": uri, "version": 4 }, "contentChanges": [ { "text": "task t {" } ] }),
    );
    assert_eq!(c.diagnostics(uri, Some(4))[0]["code"], "E0004");
    // Closing clears the diagnostics.
    c.notify(
        "textDocument/didClose",
        json!({ "textDocument": { "uri": uri } }),
    );
    assert!(c.diagnostics(uri, None).is_empty());
    assert_eq!(c.finish(), Exit::Clean);
}

fn hover_text(c: &mut Client, uri: &str, text: &str, offset: usize) -> String {
    let h = c.result("textDocument/hover", at(uri, text, offset));
    assert_eq!(
        h["contents"]["kind"],
        "markdown",
        "{h} at {offset}: {:?}",
        &text[offset..offset + 10]
    );
    h["contents"]["value"].as_str().unwrap().to_string()
}

#[test]
fn hovers() {
    let mut c = Client::start(vscode_like());
    let uri = "untitled:hover.task";
    c.open(uri, TASK);
    // A signal: type, binding, the docs of the fields it reads.
    let h = hover_text(&mut c, uri, TASK, TASK.find("(d <= 0.2)").unwrap() + 1);
    assert!(
        h.contains("signal d: scalar = norm(obs.achieved_goal - obs.desired_goal)"),
        "{h}"
    );
    assert!(
        h.contains("`obs.desired_goal`: vec3 — Target position (m)."),
        "{h}"
    );
    // A spec: as written, and as checked with intervals in samples (2 s = 50 samples).
    let h = hover_text(&mut c, uri, TASK, TASK.find("reach &&").unwrap());
    assert!(
        h.contains("spec reach = eventually[0, 2s] (d <= 0.2)"),
        "{h}"
    );
    assert!(h.contains("checked (intervals in samples)"), "{h}");
    assert!(h.contains("eventually[0, 50] (d <= 0.2)"), "{h}");
    assert!(h.contains("scale 0.2 (inferred)"), "{h}");
    // And as optimised: the robustness expression of the IR.
    assert!(
        h.contains("optimised:") && h.contains("eventually[0, 50] (0.2 - d)"),
        "{h}"
    );
    // A hyperparameter: meaning, range, default; the hover covers the key.
    let off = TASK.find("gamma").unwrap();
    let hv = c.result("textDocument/hover", at(uri, TASK, off + 2));
    let h = hv["contents"]["value"].as_str().unwrap();
    assert!(
        h.contains("Discount factor γ") && h.contains("a number in (0, 1]"),
        "{h}"
    );
    assert!(h.contains("default `0.99`"), "{h}");
    let (s, e) = range_of(&hv["range"]);
    assert_eq!(
        (s, e.1 - s.1),
        (
            (8, off as u64 - TASK[..off].rfind('\n').unwrap() as u64 - 1),
            5
        )
    );
    // An env option, an observation field, the env id, a function, a keyword.
    let h = hover_text(&mut c, uri, TASK, TASK.find("reward_type").unwrap());
    assert!(h.contains("sparse (-1 until success)"), "{h}");
    let h = hover_text(&mut c, uri, TASK, TASK.find("achieved_goal").unwrap());
    assert!(h.contains("obs.achieved_goal: vec3"), "{h}");
    let h = hover_text(&mut c, uri, TASK, TASK.find("PandaReach").unwrap());
    assert!(h.contains("sample period 0.04 s"), "{h}");
    let h = hover_text(&mut c, uri, TASK, TASK.find("first_time").unwrap());
    assert!(h.contains("first_time(φ) -> time"), "{h}");
    let h = hover_text(&mut c, uri, TASK, TASK.find("always").unwrap());
    assert!(h.contains("minimum"), "{h}");
    // Nothing under the cursor.
    assert_eq!(
        c.result(
            "textDocument/hover",
            at(uri, TASK, TASK.find("{ source").unwrap())
        ),
        Value::Null
    );

    // A half-typed file still has hovers; the checked form waits for a clean file.
    let half = "task t {\n  env panda_gym \"PandaReach-v3\"\n  signal d: scalar = norm(obs.achieved_goal - obs.desired_goal)\n  spec reach = eventually (d <= 0.2)\n  spec broken = always (d <\n";
    c.open("untitled:half.task", half);
    let h = hover_text(
        &mut c,
        "untitled:half.task",
        half,
        half.find("(d <= ").unwrap() + 1,
    );
    assert!(h.contains("signal d: scalar"), "{h}");
    let h = hover_text(
        &mut c,
        "untitled:half.task",
        half,
        half.find("reach").unwrap(),
    );
    assert!(
        h.contains("checked (intervals in samples)") && h.contains("eventually (d <= 0.2)"),
        "{h}"
    );
    let at_broken = half.find("broken").unwrap();
    let h = hover_text(&mut c, "untitled:half.task", half, at_broken);
    assert!(h.contains("no checked form: this spec has errors"), "{h}");
    assert_eq!(c.finish(), Exit::Clean);
}

fn labels(c: &mut Client, uri: &str, text: &str, offset: usize) -> Vec<String> {
    let r = c.result("textDocument/completion", at(uri, text, offset));
    r.as_array()
        .unwrap()
        .iter()
        .map(|i| i["label"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn completion() {
    let mut c = Client::start(vscode_like());
    let uri = "untitled:complete.task";
    // Typing a new signal binding: observation fields of the declared env.
    let text = TASK.replace("  demos {", "  signal v: vec3 = obs.\n  demos {");
    c.open(uri, &text);
    let l = labels(&mut c, uri, &text, text.find("obs.\n").unwrap() + 4);
    assert!(
        l.contains(&"achieved_goal".to_string()) && l.contains(&"ee_vel".to_string()),
        "{l:?}"
    );
    // Spec names, signal names, temporal keywords, functions in a spec.
    let text = TASK.replace("  demos {", "  spec more = \n  demos {");
    c.open(uri, &text);
    let l = labels(&mut c, uri, &text, text.find("more = ").unwrap() + 7);
    for want in ["d", "reach", "quick", "eventually", "first_time", "norm"] {
        assert!(l.contains(&want.to_string()), "{want} in {l:?}");
    }
    // Keys of a block, without those already set; values of a key.
    let text = TASK.replace("gamma = 0.95 }", "gamma = 0.95,  }");
    c.open(uri, &text);
    let l = labels(&mut c, uri, &text, text.find("0.95, ").unwrap() + 6);
    assert!(
        l.contains(&"batch".to_string()) && !l.contains(&"gamma".to_string()),
        "{l:?}"
    );
    let text = TASK.replace("algo = sac", "algo = ");
    c.open(uri, &text);
    let l = labels(&mut c, uri, &text, text.find("algo = ").unwrap() + 7);
    assert_eq!(l, ["tqc", "sac", "a2c", "ppo", "bc", "gail", "airl"]);
    // Env kinds, declaration keywords.
    let text = "task t {\n  env \n}\n";
    c.open(uri, text);
    let l = labels(&mut c, uri, text, text.find("env ").unwrap() + 4);
    assert_eq!(l, ["robosuite", "panda_gym", "gymnasium"]);
    let text = "task t {\n  \n}\n";
    c.open(uri, text);
    let r = c.result("textDocument/completion", at(uri, text, 11));
    let items = r.as_array().unwrap();
    let signal = items.iter().find(|i| i["label"] == "signal").unwrap();
    assert_eq!(signal["insertTextFormat"], 2, "a snippet");
    assert_eq!(c.finish(), Exit::Clean);
}

#[test]
fn definition_references_highlight_rename() {
    let mut c = Client::start(vscode_like());
    let uri = "untitled:nav.task";
    c.open(uri, TASK);
    let use_of_d = TASK.find("(d <= 0.2)").unwrap() + 1;
    let decl = TASK.find("d: scalar").unwrap();
    let r = c.result("textDocument/definition", at(uri, TASK, use_of_d));
    assert_eq!(r["uri"], uri);
    assert_eq!(r["range"]["start"], pos(TASK, decl));
    let refs = c.result(
        "textDocument/references",
        json!({ "textDocument": { "uri": uri }, "position": pos(TASK, decl), "context": { "includeDeclaration": true } }),
    );
    assert_eq!(refs.as_array().unwrap().len(), 3);
    let refs = c.result(
        "textDocument/references",
        json!({ "textDocument": { "uri": uri }, "position": pos(TASK, TASK.find("reach &&").unwrap()), "context": { "includeDeclaration": false } }),
    );
    assert_eq!(refs.as_array().unwrap().len(), 1);
    let hl = c.result("textDocument/documentHighlight", at(uri, TASK, decl));
    assert_eq!(hl.as_array().unwrap().len(), 3);
    let edit = c.result(
        "textDocument/rename",
        json!({ "textDocument": { "uri": uri }, "position": pos(TASK, use_of_d), "newName": "dist" }),
    );
    assert_eq!(edit["changes"][uri].as_array().unwrap().len(), 3);
    let bad = c.request(
        "textDocument/rename",
        json!({ "textDocument": { "uri": uri }, "position": pos(TASK, use_of_d), "newName": "always" }),
    );
    assert!(bad.error.is_some());
    assert_eq!(
        c.result(
            "textDocument/definition",
            at(uri, TASK, TASK.find("sac").unwrap())
        ),
        Value::Null
    );
    assert_eq!(c.finish(), Exit::Clean);
}

#[test]
fn document_symbols() {
    let mut c = Client::start(vscode_like());
    let uri = "untitled:sym.task";
    c.open(uri, TASK);
    let s = c.result(
        "textDocument/documentSymbol",
        json!({ "textDocument": { "uri": uri } }),
    );
    let task = &s[0];
    assert_eq!(task["name"], "t");
    let names: Vec<&str> = task["children"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "env panda_gym \"PandaReach-v3\"",
            "d",
            "reach",
            "quick",
            "demos",
            "reward",
            "learn"
        ]
    );
    assert_eq!(c.finish(), Exit::Clean);
    // Flat for clients without hierarchical symbols.
    let mut c = Client::start(json!({}));
    c.open(uri, TASK);
    let s = c.result(
        "textDocument/documentSymbol",
        json!({ "textDocument": { "uri": uri } }),
    );
    assert!(s
        .as_array()
        .unwrap()
        .iter()
        .any(|x| x["name"] == "gamma" && x["containerName"] == "learn"));
    assert_eq!(c.finish(), Exit::Clean);
}

fn apply_edits(text: &str, edits: &[Value]) -> String {
    let offset = |p: &Value| {
        let (line, ch) = (
            p["line"].as_u64().unwrap() as usize,
            p["character"].as_u64().unwrap() as usize,
        );
        let start: usize = text.split_inclusive('\n').take(line).map(str::len).sum();
        let mut units = 0;
        let mut off = start;
        for c in text[start..].chars() {
            if units >= ch || c == '\n' {
                break;
            }
            units += c.len_utf16();
            off += c.len_utf8();
        }
        off
    };
    let mut edits: Vec<_> = edits.iter().collect();
    edits.sort_by_key(|e| std::cmp::Reverse(offset(&e["range"]["start"])));
    let mut out = text.to_string();
    for e in edits {
        let (s, t) = (offset(&e["range"]["start"]), offset(&e["range"]["end"]));
        out.replace_range(s..t, e["newText"].as_str().unwrap());
    }
    out
}

#[test]
fn formatting_uses_the_shared_formatter() {
    let mut c = Client::start(vscode_like());
    let uri = "untitled:fmt.task";
    let messy = TASK.replace(
        "  spec reach = eventually[0, 2s]",
        "spec   reach=eventually [0,2s]",
    );
    c.open(uri, &messy);
    let p = json!({ "textDocument": { "uri": uri }, "options": { "tabSize": 2, "insertSpaces": true } });
    let edits = c.result("textDocument/formatting", p.clone());
    let formatted = apply_edits(&messy, edits.as_array().unwrap());
    assert_eq!(
        formatted,
        stlc_compiler::format::format_source(&messy).unwrap()
    );
    assert!(formatted.contains("\n  spec reach = eventually[0, 2s] (d <= 0.2)\n"));
    // Already formatted: no edits. Syntax errors: left alone.
    c.notify(
        "textDocument/didChange",
        json!({ "textDocument": { "uri": uri, "version": 2 }, "contentChanges": [ { "text": formatted } ] }),
    );
    assert_eq!(c.result("textDocument/formatting", p.clone()), json!([]));
    c.notify(
        "textDocument/didChange",
        json!({ "textDocument": { "uri": uri, "version": 3 }, "contentChanges": [ { "text": "task t { spec = }" } ] }),
    );
    assert_eq!(c.result("textDocument/formatting", p), Value::Null);
    assert_eq!(c.finish(), Exit::Clean);
}

/// Every quick fix offered over the whole of `text`, applied one at a time.
fn quick_fixes(c: &mut Client, uri: &str, text: &str, offset: usize) -> Vec<(String, String)> {
    let p = json!({
        "textDocument": { "uri": uri },
        "range": { "start": pos(text, offset), "end": pos(text, offset) },
        "context": { "diagnostics": [], "only": ["quickfix"] }
    });
    let actions = c.result("textDocument/codeAction", p);
    actions
        .as_array()
        .unwrap()
        .iter()
        .map(|a| {
            assert_eq!(a["kind"], "quickfix");
            assert_eq!(a["diagnostics"].as_array().unwrap().len(), 1);
            let edits = a["edit"]["changes"][uri].as_array().unwrap();
            (
                a["title"].as_str().unwrap().to_string(),
                apply_edits(text, edits),
            )
        })
        .collect()
}

#[test]
fn did_you_mean_diagnostics_have_quick_fixes() {
    let mut c = Client::start(vscode_like());
    assert_eq!(
        c.capabilities["codeActionProvider"]["codeActionKinds"],
        json!(["quickfix"])
    );
    let uri = "untitled:typos.task";
    let text = "task t {\n  env panda_gym \"PandaReach-v3\"\n  signal d: scalar = norm(obs.achieved_goal - obs.desird_goal)\n  spec reach = eventually (d <= 0.2)\n  demos { source = expert, count = 5 }\n  reward { model = mlp[200, 200], range = 1.0 }\n  learn { algo = sacc, her = true, timesteps = 2e5, frontier = merge(meen) }\n}\n";
    let diags = c.open(uri, text);
    assert_eq!(diags.len(), 3, "{diags:?}");
    let mut fixed = text.to_string();
    for (typo, title) in [
        ("desird_goal", "Replace `desird_goal` with `desired_goal`"),
        ("sacc", "Replace `sacc` with `sac`"),
        ("meen", "Replace `meen` with `mean`"),
    ] {
        let got = quick_fixes(&mut c, uri, text, text.find(typo).unwrap() + 1);
        assert_eq!(got.len(), 1, "{typo}: {got:?}");
        assert_eq!(got[0].0, title);
        let replacement = title.rsplit('`').nth(1).unwrap();
        assert_eq!(got[0].1, text.replacen(typo, replacement, 1));
        fixed = fixed.replacen(typo, replacement, 1);
    }
    // Applied together, the file checks clean; away from a mistake there is nothing.
    assert!(stlc_compiler::check_source(&fixed, None)
        .diagnostics
        .is_empty());
    assert!(quick_fixes(&mut c, uri, text, 0).is_empty());
    // A client that asks only for refactorings gets none.
    let p = json!({
        "textDocument": { "uri": uri },
        "range": { "start": pos(text, text.find("sacc").unwrap()), "end": pos(text, text.find("sacc").unwrap()) },
        "context": { "diagnostics": [], "only": ["refactor"] }
    });
    assert_eq!(c.result("textDocument/codeAction", p), json!([]));
    assert_eq!(c.finish(), Exit::Clean);
}

#[test]
fn protocol_errors_do_not_stop_the_server() {
    // Before `initialize`.
    let mut c = Client::start_uninitialised();
    let r = c.request("textDocument/hover", json!({}));
    assert_eq!(r.error.unwrap().code, -32002);
    c.notify("exit", Value::Null);
    assert_eq!(
        c.server.take().unwrap().join().unwrap(),
        Exit::WithoutShutdown
    );

    let mut c = Client::start(vscode_like());
    let r = c.request("workspace/frobnicate", json!({}));
    assert_eq!(r.error.unwrap().code, -32601, "MethodNotFound");
    let r = c.request("textDocument/hover", json!({ "nonsense": true }));
    assert_eq!(r.error.unwrap().code, -32602, "InvalidParams");
    // Notifications with bad parameters or for unknown documents are ignored.
    c.notify("textDocument/didChange", json!({ "garbage": 1 }));
    c.notify("textDocument/didOpen", json!(null));
    c.notify("$/unknownNotification", json!({}));
    c.notify(
        "textDocument/didChange",
        json!({ "textDocument": { "uri": "untitled:never-opened", "version": 5 }, "contentChanges": [
            { "range": { "start": { "line": 0, "character": 0 }, "end": { "line": 0, "character": 0 } }, "text": "x" }
        ] }),
    );
    // Requests for documents that are not open answer null.
    assert_eq!(
        c.result("textDocument/hover", at("untitled:nope", "", 0)),
        Value::Null
    );
    assert_eq!(
        c.result(
            "textDocument/documentSymbol",
            json!({ "textDocument": { "uri": "untitled:nope" } })
        ),
        Value::Null
    );
    // After shutdown: requests are refused, exit ends the session cleanly.
    let r = c.request("shutdown", Value::Null);
    assert!(r.error.is_none());
    let r = c.request("textDocument/hover", at("untitled:nope", "", 0));
    assert_eq!(r.error.unwrap().code, -32600, "InvalidRequest");
    c.notify("exit", Value::Null);
    assert_eq!(c.server.take().unwrap().join().unwrap(), Exit::Clean);

    // Exit without shutdown.
    let mut c = Client::start(vscode_like());
    c.notify("exit", Value::Null);
    assert_eq!(
        c.server.take().unwrap().join().unwrap(),
        Exit::WithoutShutdown
    );
    // The client going away.
    let c = Client::start(vscode_like());
    let Client { conn, server, .. } = c;
    drop(conn);
    assert_eq!(server.unwrap().join().unwrap(), Exit::Disconnected);
}

/// A small deterministic generator (xorshift), so failures reproduce.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn pick<'a>(&mut self, xs: &[&'a str]) -> &'a str {
        xs[self.below(xs.len())]
    }
}

const PIECES: &[&str] = &[
    "",
    " ",
    "\n",
    "x",
    "d",
    "obs.",
    "obs.achieved_goal",
    "(",
    ")",
    "{",
    "}",
    "[",
    "]",
    ",",
    "=",
    "<= 0.2",
    "spec s = ",
    "signal q: scalar = ",
    "always ",
    "eventually[0, 5] ",
    "&&",
    "\"",
    "// φ ≤ 𝄞\n",
    "φ",
    "≤",
    "𝄞",
    "2.5s",
    "learn { algo = sac }",
    "task",
    "}\n}",
    "-",
    "!",
];

fn random_char_boundary(rng: &mut Rng, text: &str) -> usize {
    let mut o = rng.below(text.len() + 1);
    while !text.is_char_boundary(o) {
        o -= 1;
    }
    o
}

#[test]
fn random_edits_keep_server_and_client_in_sync() {
    let mut c = Client::start(vscode_like());
    let uri = "untitled:fuzz.task";
    let mut model = TASK.to_string();
    c.open(uri, &model);
    let mut rng = Rng(0x5eed_1234_abcd_ef01);
    let mut version = 1;
    for step in 0..600 {
        version += 1;
        let a = random_char_boundary(&mut rng, &model);
        let b = random_char_boundary(&mut rng, &model);
        let (s, e) = (a.min(b), a.max(b));
        // Mostly small deletions, so the text stays of a reasonable size.
        let e = if rng.below(4) == 0 {
            e
        } else {
            s + (e - s).min(rng.below(6))
        };
        let mut e = e.min(model.len());
        while !model.is_char_boundary(e) {
            e += 1;
        }
        let new = rng.pick(PIECES);
        let change =
            json!({ "range": { "start": pos(&model, s), "end": pos(&model, e) }, "text": new });
        model.replace_range(s..e, new);
        c.notify(
            "textDocument/didChange",
            json!({ "textDocument": { "uri": uri, "version": version }, "contentChanges": [change] }),
        );
        // Requests interleaved with the edits, anywhere in the text.
        if step % 7 == 0 {
            let o = random_char_boundary(&mut rng, &model);
            let method = rng.pick(&[
                "textDocument/hover",
                "textDocument/completion",
                "textDocument/definition",
                "textDocument/documentHighlight",
            ]);
            let r = c.request(method, at(uri, &model, o));
            assert!(r.error.is_none(), "{method} at step {step}: {:?}", r.error);
            let r = c.request(
                "textDocument/documentSymbol",
                json!({ "textDocument": { "uri": uri } }),
            );
            assert!(r.error.is_none());
        }
        if step % 50 == 0 {
            let r = c.request("textDocument/formatting", json!({ "textDocument": { "uri": uri }, "options": { "tabSize": 2, "insertSpaces": true } }));
            assert!(
                r.error.is_none(),
                "formatting at step {step}: {:?}",
                r.error
            );
        }
    }
    // The server's text is the client's: its last diagnostics are those of the model.
    let d = c.diagnostics(uri, Some(version));
    assert_eq!(got(&d), expected(&model, None));
    assert_eq!(c.finish(), Exit::Clean);
}

#[test]
fn stale_out_of_order_and_out_of_range_edits_never_crash() {
    let mut c = Client::start(vscode_like());
    let uri = "untitled:chaos.task";
    c.open(uri, TASK);
    let mut rng = Rng(0xdead_beef_cafe_f00d);
    for step in 0..400 {
        let p = |rng: &mut Rng| json!({ "line": rng.below(40) as i64, "character": rng.below(200) as i64 });
        let change = match rng.below(5) {
            0 => json!({ "text": rng.pick(PIECES) }),
            _ => {
                json!({ "range": { "start": p(&mut rng), "end": p(&mut rng) }, "text": rng.pick(PIECES) })
            }
        };
        // Versions that go backwards and repeat, and the odd lone `\r`.
        let version = [1, 0, 7, 3, 1000, -1][rng.below(6)];
        let text_piece = if rng.below(10) == 0 {
            json!({ "range": { "start": p(&mut rng), "end": p(&mut rng) }, "text": "\r" })
        } else {
            change
        };
        c.notify(
            "textDocument/didChange",
            json!({ "textDocument": { "uri": uri, "version": version }, "contentChanges": [text_piece] }),
        );
        if step % 5 == 0 {
            let position = p(&mut rng);
            for method in [
                "textDocument/hover",
                "textDocument/completion",
                "textDocument/references",
            ] {
                let mut params = json!({ "textDocument": { "uri": uri }, "position": position });
                if method == "textDocument/references" {
                    params["context"] = json!({ "includeDeclaration": true });
                }
                let r = c.request(method, params);
                assert!(r.error.is_none(), "{method}: {:?}", r.error);
            }
            let r = c.request("textDocument/formatting", json!({ "textDocument": { "uri": uri }, "options": { "tabSize": 2, "insertSpaces": true } }));
            assert!(r.error.is_none(), "{:?}", r.error);
        }
    }
    assert_eq!(c.finish(), Exit::Clean);
}

#[test]
fn pathological_documents_get_answers() {
    let mut c = Client::start(vscode_like());
    let deep = format!(
        "task t {{\n  signal d: scalar = obs.x\n  spec s = {}d < 1{}\n}}\n",
        "always (".repeat(400),
        ")".repeat(400)
    );
    let docs = [
        String::new(),
        "// only a comment φ".to_string(),
        "(".repeat(50_000),
        "{".repeat(50_000),
        "task t { ".to_string() + &"spec s = x < 1 ".repeat(20_000),
        deep,
        "x".repeat(1_000_000),
        "task t { \u{0} \u{feff} \"unterminated\n spec s = φ }".to_string(),
    ];
    for (i, text) in docs.iter().enumerate() {
        let uri = format!("untitled:patho{i}.task");
        let t = Instant::now();
        let diags = c.open(&uri, text);
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "document {i} took {:?}",
            t.elapsed()
        );
        assert!(diags.len() <= text.len() + 1);
        let end = text.len();
        for method in [
            "textDocument/hover",
            "textDocument/completion",
            "textDocument/definition",
        ] {
            let r = c.request(method, at(&uri, text, end));
            assert!(r.error.is_none(), "{method} on document {i}: {:?}", r.error);
        }
        let r = c.request(
            "textDocument/formatting",
            json!({ "textDocument": { "uri": uri }, "options": { "tabSize": 2, "insertSpaces": true } }),
        );
        assert!(r.error.is_none(), "formatting document {i}: {:?}", r.error);
        let r = c.request(
            "textDocument/documentSymbol",
            json!({ "textDocument": { "uri": uri } }),
        );
        assert!(r.error.is_none());
        c.notify(
            "textDocument/didClose",
            json!({ "textDocument": { "uri": uri } }),
        );
    }
    assert_eq!(c.finish(), Exit::Clean);
}

#[test]
fn diagnostics_are_capped_errors_first_with_a_note_on_the_rest() {
    use stlc_lsp::server::Options;
    // 1 200 unused signals (warnings) above 30 unknown keys (errors): before the cap,
    // every one of them was published on every change. (`features = inputs`, or the
    // reward model would read every signal and none would be unused.)
    let mut text = String::from("task t {\n  env robosuite \"Door\"\n");
    for i in 0..1200 {
        text.push_str(&format!("  signal s{i}: scalar = obs.hinge_qpos\n"));
    }
    text.push_str("  spec p = s0 < 1\n  demos { source = expert, count = 5 }\n");
    text.push_str("  reward { model = mlp[200, 200], range = 1.0, features = inputs }\n");
    text.push_str("  learn { algo = sac, timesteps = 1000");
    for i in 0..30 {
        text.push_str(&format!(",\n    gama{i} = 0.9"));
    }
    text.push_str(" }\n}\n");
    let all = stlc_compiler::check_source(&text, None).diagnostics;
    assert_eq!(all.len(), 1199 + 30);
    let errors = all.iter().filter(|d| d.is_error()).count();
    assert_eq!(errors, 30);

    let (server, client) = Connection::memory();
    let opts = Options {
        max_diagnostics: 1000,
        ..Options::default()
    };
    let mut c = Client {
        conn: client,
        server: Some(std::thread::spawn(move || {
            stlc_lsp::serve_with(&server, opts).expect("protocol error")
        })),
        next_id: 0,
        notifications: VecDeque::new(),
        capabilities: Value::Null,
    };
    c.result(
        "initialize",
        json!({ "processId": null, "rootUri": null, "capabilities": vscode_like() }),
    );
    let uri = "untitled:many.task";
    let d = c.open(uri, &text);
    assert_eq!(d.len(), 1001);
    let (shown, note) = d.split_at(1000);
    // Every error is shown, the rest of the room goes to the first warnings.
    assert_eq!(
        shown.iter().filter(|d| d["severity"] == 1).count(),
        errors,
        "all errors shown"
    );
    let lines: Vec<u64> = shown
        .iter()
        .map(|d| d["range"]["start"]["line"].as_u64().unwrap())
        .collect();
    assert!(lines.windows(2).all(|w| w[0] <= w[1]), "in file order");
    let note = &note[0];
    assert_eq!(note["severity"], 3, "information");
    let msg = note["message"].as_str().unwrap();
    let left = all.len() - 1000;
    assert!(
        msg.starts_with(&format!(
            "{left} more diagnostics not shown (0 errors, {left} warnings)"
        )),
        "{msg}"
    );
    assert!(msg.contains("`stlc check` lists them all"), "{msg}");
    // Under the cap, nothing changes: the fixed file gets exactly `stlc check`'s list.
    let small = "task t {\n  env robosuite \"Door\"\n  signal a: scalar = obs.hinge_qpos\n}\n";
    let d = c.open("untitled:few.task", small);
    assert_eq!(got(&d), expected(small, None));
    assert_eq!(c.finish(), Exit::Clean);
}
