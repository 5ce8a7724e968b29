//! The message loop: initialisation, dispatch of requests and notifications, publishing
//! diagnostics, shutdown and exit.
//!
//! Diagnostics are debounced: a change is checked and published once no other change
//! has come for [`DEBOUNCE`] (an open or a save at once), so a burst of keystrokes costs
//! one check, not one per keystroke; requests always see the latest text. At most
//! [`diagnostics::MAX_DIAGNOSTICS`] are published per document.
//! A handler that panics answers its request with an internal error instead of taking
//! the server down; unknown methods get `MethodNotFound`, bad parameters
//! `InvalidParams`, and requests after `shutdown` `InvalidRequest`.

use std::collections::HashMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::{Duration, Instant};

use crossbeam_channel::RecvTimeoutError;

use lsp_server::{Connection, ErrorCode, Message, Notification, ProtocolError, Request, Response};
use lsp_types::{
    CodeAction, CodeActionKind, CodeActionOptions, CodeActionOrCommand,
    CodeActionProviderCapability, CompletionItem, CompletionItemKind, CompletionOptions,
    CompletionResponse, CompletionTextEdit, DocumentHighlight, DocumentHighlightKind,
    DocumentSymbol, DocumentSymbolResponse, Documentation, GotoDefinitionResponse, Hover,
    HoverContents, HoverProviderCapability, InsertTextFormat, Location, MarkupContent, MarkupKind,
    OneOf, Position, PositionEncodingKind, PrepareRenameResponse, PublishDiagnosticsParams, Range,
    RenameOptions, SaveOptions, ServerCapabilities, SymbolInformation, SymbolKind,
    TextDocumentContentChangeEvent, TextDocumentSyncCapability, TextDocumentSyncKind,
    TextDocumentSyncOptions, TextDocumentSyncSaveOptions, TextEdit, Uri, WorkspaceEdit,
};
use serde_json::{json, Value};

use super::completion::{self, ItemKind};
use super::document::{Document, DocumentStore};
use super::symbols::{self, Symbol};
use super::{diagnostics, hover, navigation, quick_fixes};

/// How the session ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// `exit` after `shutdown`: exit code 0.
    Clean,
    /// `exit` without `shutdown`: exit code 1.
    WithoutShutdown,
    /// The client went away without `exit`.
    Disconnected,
}

/// How long the server waits after a change, for the next one, before it checks the
/// document and publishes its diagnostics. Long enough to span the gaps between
/// keystrokes of fast typing, short enough to feel immediate when typing stops.
pub const DEBOUNCE: Duration = Duration::from_millis(200);

/// The server's tunables; [`serve`] uses the defaults.
#[derive(Debug, Clone, Copy)]
pub struct Options {
    /// See [`DEBOUNCE`].
    pub debounce: Duration,
    /// See [`diagnostics::MAX_DIAGNOSTICS`].
    pub max_diagnostics: usize,
}

impl Default for Options {
    fn default() -> Options {
        Options {
            debounce: DEBOUNCE,
            max_diagnostics: diagnostics::MAX_DIAGNOSTICS,
        }
    }
}

/// What the server advertises.
pub fn capabilities() -> ServerCapabilities {
    ServerCapabilities {
        position_encoding: Some(PositionEncodingKind::UTF16),
        text_document_sync: Some(TextDocumentSyncCapability::Options(
            TextDocumentSyncOptions {
                open_close: Some(true),
                change: Some(TextDocumentSyncKind::INCREMENTAL),
                will_save: None,
                will_save_wait_until: None,
                save: Some(TextDocumentSyncSaveOptions::SaveOptions(SaveOptions {
                    include_text: Some(false),
                })),
            },
        )),
        hover_provider: Some(HoverProviderCapability::Simple(true)),
        completion_provider: Some(CompletionOptions {
            trigger_characters: Some(vec![".".into(), "\"".into()]),
            resolve_provider: Some(false),
            ..Default::default()
        }),
        definition_provider: Some(OneOf::Left(true)),
        references_provider: Some(OneOf::Left(true)),
        document_highlight_provider: Some(OneOf::Left(true)),
        document_symbol_provider: Some(OneOf::Left(true)),
        document_formatting_provider: Some(OneOf::Left(true)),
        rename_provider: Some(OneOf::Right(RenameOptions {
            prepare_provider: Some(true),
            work_done_progress_options: Default::default(),
        })),
        code_action_provider: Some(CodeActionProviderCapability::Options(CodeActionOptions {
            code_action_kinds: Some(vec![CodeActionKind::QUICKFIX]),
            resolve_provider: Some(false),
            work_done_progress_options: Default::default(),
        })),
        ..Default::default()
    }
}

/// What the client can take, read leniently from `initialize`'s parameters.
#[derive(Debug, Clone, Copy, Default)]
struct ClientCaps {
    related_information: bool,
    snippets: bool,
    hierarchical_symbols: bool,
    markdown: bool,
}

impl ClientCaps {
    fn from_params(p: &Value) -> ClientCaps {
        let td = &p["capabilities"]["textDocument"];
        let flag = |v: &Value| v.as_bool().unwrap_or(false);
        ClientCaps {
            related_information: flag(&td["publishDiagnostics"]["relatedInformation"]),
            snippets: flag(&td["completion"]["completionItem"]["snippetSupport"]),
            hierarchical_symbols: flag(&td["documentSymbol"]["hierarchicalDocumentSymbolSupport"]),
            markdown: td["hover"]["contentFormat"]
                .as_array()
                .is_some_and(|a| a.iter().any(|f| f == "markdown")),
        }
    }
}

struct Server<'c> {
    conn: &'c Connection,
    docs: DocumentStore,
    caps: ClientCaps,
    /// Documents whose diagnostics are out of date, in the order they changed.
    dirty: Vec<Uri>,
    /// When to publish them: [`Options::debounce`] after the last change.
    due: Option<Instant>,
    opts: Options,
    shutdown: bool,
}

/// Serves one session on `conn`: waits for `initialize`, then handles messages until
/// `exit`.
pub fn serve(conn: &Connection) -> Result<Exit, ProtocolError> {
    serve_with(conn, Options::default())
}

/// [`serve`] with other [`Options`].
pub fn serve_with(conn: &Connection, opts: Options) -> Result<Exit, ProtocolError> {
    let caps = loop {
        let msg = match conn.receiver.recv() {
            Ok(m) => m,
            Err(_) => return Ok(Exit::Disconnected),
        };
        match msg {
            Message::Request(req) if req.method == "initialize" => {
                let caps = ClientCaps::from_params(&req.params);
                let result = json!({
                    "capabilities": capabilities(),
                    "serverInfo": { "name": "stlc", "version": env!("CARGO_PKG_VERSION") },
                });
                send(conn, Response::new_ok(req.id, result).into());
                break caps;
            }
            Message::Request(req) => send(
                conn,
                Response::new_err(
                    req.id,
                    ErrorCode::ServerNotInitialized as i32,
                    "the server is not initialised yet".into(),
                )
                .into(),
            ),
            Message::Notification(n) if n.method == "exit" => return Ok(Exit::WithoutShutdown),
            _ => {}
        }
    };
    let mut server = Server {
        conn,
        docs: DocumentStore::default(),
        caps,
        dirty: Vec::new(),
        due: None,
        opts,
        shutdown: false,
    };
    server.run()
}

fn send(conn: &Connection, msg: Message) {
    // A closed channel means the client is gone; the loop notices on its next receive.
    let _ = conn.sender.send(msg);
}

/// A notification's parameters; a note on stderr when they do not fit (the protocol
/// has no reply for notifications, and silently dropping an edit would leave the
/// server's text different from the editor's without a trace).
fn notification_params<P: serde::de::DeserializeOwned>(method: &str, params: Value) -> Option<P> {
    match serde_json::from_value(params) {
        Ok(p) => Some(p),
        Err(e) => {
            eprintln!("stlc lsp: ignored `{method}`: bad parameters: {e}");
            None
        }
    }
}

/// Why a request could not be answered.
enum Failure {
    Params(String),
    Failed(String),
}

type Answer = Result<Value, Failure>;

fn params<P: serde::de::DeserializeOwned>(v: Value) -> Result<P, Failure> {
    serde_json::from_value(v).map_err(|e| Failure::Params(e.to_string()))
}

fn to_value<T: serde::Serialize>(t: T) -> Answer {
    serde_json::to_value(t).map_err(|e| Failure::Failed(e.to_string()))
}

impl Server<'_> {
    fn run(&mut self) -> Result<Exit, ProtocolError> {
        loop {
            // Messages already queued come first (`recv_deadline` takes them even when
            // the deadline has passed), so a burst of edits costs one check.
            let msg = match self.due {
                Some(due) => match self.conn.receiver.recv_deadline(due) {
                    Ok(m) => m,
                    Err(RecvTimeoutError::Timeout) => {
                        self.publish_dirty();
                        continue;
                    }
                    Err(RecvTimeoutError::Disconnected) => return Ok(Exit::Disconnected),
                },
                None => match self.conn.receiver.recv() {
                    Ok(m) => m,
                    Err(_) => return Ok(Exit::Disconnected),
                },
            };
            match msg {
                Message::Request(req) => self.request(req),
                Message::Notification(n) if n.method == "exit" => {
                    return Ok(if self.shutdown {
                        Exit::Clean
                    } else {
                        Exit::WithoutShutdown
                    });
                }
                Message::Notification(n) => {
                    if !self.shutdown {
                        let method = n.method.clone();
                        let r = catch_unwind(AssertUnwindSafe(|| self.notification(n)));
                        if r.is_err() {
                            eprintln!("stlc lsp: handler for `{method}` panicked");
                        }
                    }
                }
                Message::Response(r) => {
                    eprintln!(
                        "stlc lsp: ignored a response (id {}): the server sends no requests",
                        r.id
                    );
                }
            }
        }
    }

    fn respond(&self, resp: Response) {
        send(self.conn, resp.into());
    }

    fn request(&mut self, req: Request) {
        let id = req.id.clone();
        if self.shutdown {
            self.respond(Response::new_err(
                id,
                ErrorCode::InvalidRequest as i32,
                "the server is shutting down".into(),
            ));
            return;
        }
        if req.method == "shutdown" {
            self.shutdown = true;
            self.respond(Response::new_ok(id, Value::Null));
            return;
        }
        let method = req.method.clone();
        let answer = catch_unwind(AssertUnwindSafe(|| self.dispatch(req)));
        let resp = match answer {
            Ok(Some(Ok(v))) => Response::new_ok(id, v),
            Ok(Some(Err(Failure::Params(m)))) => {
                Response::new_err(id, ErrorCode::InvalidParams as i32, m)
            }
            Ok(Some(Err(Failure::Failed(m)))) => {
                Response::new_err(id, ErrorCode::RequestFailed as i32, m)
            }
            Ok(None) => Response::new_err(
                id,
                ErrorCode::MethodNotFound as i32,
                format!("unsupported method `{method}`"),
            ),
            Err(_) => Response::new_err(
                id,
                ErrorCode::InternalError as i32,
                format!("the handler for `{method}` failed"),
            ),
        };
        self.respond(resp);
    }

    /// `None` for a method the server does not know.
    fn dispatch(&mut self, req: Request) -> Option<Answer> {
        let p = req.params;
        Some(match req.method.as_str() {
            "textDocument/hover" => self.hover(p),
            "textDocument/completion" => self.completion(p),
            "textDocument/definition" => self.definition(p),
            "textDocument/references" => self.references(p),
            "textDocument/documentHighlight" => self.highlight(p),
            "textDocument/documentSymbol" => self.symbols(p),
            "textDocument/formatting" => self.formatting(p),
            "textDocument/prepareRename" => self.prepare_rename(p),
            "textDocument/rename" => self.rename(p),
            "textDocument/codeAction" => self.code_action(p),
            _ => return None,
        })
    }

    fn notification(&mut self, n: Notification) {
        match n.method.as_str() {
            "textDocument/didOpen" => {
                let Some(p) = notification_params::<lsp_types::DidOpenTextDocumentParams>(
                    &n.method, n.params,
                ) else {
                    return;
                };
                let d = p.text_document;
                self.docs.open(d.uri.clone(), d.text, d.version);
                self.mark_dirty(d.uri, false);
            }
            "textDocument/didChange" => {
                let Some(p) = notification_params::<lsp_types::DidChangeTextDocumentParams>(
                    &n.method, n.params,
                ) else {
                    return;
                };
                let uri = p.text_document.uri;
                if let Some(doc) = self.docs.get(&uri) {
                    if p.text_document.version <= doc.version {
                        eprintln!(
                            "stlc lsp: change to version {} of a document at version {}; applied anyway",
                            p.text_document.version, doc.version
                        );
                    }
                }
                if self
                    .docs
                    .change(&uri, p.text_document.version, &p.content_changes)
                {
                    self.mark_dirty(uri, true);
                } else {
                    eprintln!(
                        "stlc lsp: ignored an incremental change to `{}`, which is not open",
                        uri.as_str()
                    );
                }
            }
            "textDocument/didSave" => {
                // A demo file may have appeared: check again.
                let Some(p) = notification_params::<lsp_types::DidSaveTextDocumentParams>(
                    &n.method, n.params,
                ) else {
                    return;
                };
                if let Some(doc) = self.docs.get_mut(&p.text_document.uri) {
                    let (text, version) = (doc.text.clone(), doc.version);
                    doc.set_text(text, version);
                    self.mark_dirty(p.text_document.uri, false);
                }
            }
            "textDocument/didClose" => {
                let Some(p) = notification_params::<lsp_types::DidCloseTextDocumentParams>(
                    &n.method, n.params,
                ) else {
                    return;
                };
                let uri = p.text_document.uri;
                self.docs.close(&uri);
                self.dirty.retain(|u| u != &uri);
                self.publish(uri, vec![], None);
            }
            _ => {}
        }
    }

    /// Schedules `uri`'s diagnostics: after the debounce delay for a change (`wait`), at
    /// once otherwise. Either way the delay restarts, so the documents are checked when
    /// the last of a burst of changes has settled.
    fn mark_dirty(&mut self, uri: Uri, wait: bool) {
        if !self.dirty.contains(&uri) {
            self.dirty.push(uri);
        }
        let delay = if wait {
            self.opts.debounce
        } else {
            Duration::ZERO
        };
        self.due = Some(Instant::now() + delay);
    }

    fn publish(&self, uri: Uri, diagnostics: Vec<lsp_types::Diagnostic>, version: Option<i32>) {
        let params = PublishDiagnosticsParams {
            uri,
            diagnostics,
            version,
        };
        send(
            self.conn,
            Notification::new("textDocument/publishDiagnostics".into(), params).into(),
        );
    }

    fn publish_dirty(&mut self) {
        self.due = None;
        let related = self.caps.related_information;
        let max = self.opts.max_diagnostics;
        for uri in std::mem::take(&mut self.dirty) {
            let Some(doc) = self.docs.get_mut(&uri) else {
                continue;
            };
            let r = catch_unwind(AssertUnwindSafe(|| {
                doc.analysis();
                let diags = diagnostics::published(
                    &doc_analysis(doc).check.diagnostics,
                    &uri,
                    &doc.text,
                    &doc.index,
                    related,
                    max,
                );
                (diags, doc.version)
            }));
            match r {
                Ok((diags, version)) => self.publish(uri, diags, Some(version)),
                Err(_) => eprintln!("stlc lsp: checking `{}` failed", uri.as_str()),
            }
        }
    }

    /// The document and cursor offset of a position request.
    fn doc_at(&mut self, uri: &Uri, pos: Position) -> Option<(&mut Document, usize)> {
        let doc = self.docs.get_mut(uri)?;
        let offset = doc.offset(pos);
        doc.analysis();
        Some((doc, offset))
    }

    fn markup(&self, md: String) -> MarkupContent {
        MarkupContent {
            kind: if self.caps.markdown {
                MarkupKind::Markdown
            } else {
                MarkupKind::PlainText
            },
            value: md,
        }
    }

    fn hover(&mut self, p: Value) -> Answer {
        let p: lsp_types::HoverParams = params(p)?;
        let tp = p.text_document_position_params;
        let Some((doc, offset)) = self.doc_at(&tp.text_document.uri, tp.position) else {
            return Ok(Value::Null);
        };
        let Some(h) = hover::hover(doc_analysis(doc), &doc.text, offset) else {
            return Ok(Value::Null);
        };
        let range = doc.range(h.span);
        let contents = HoverContents::Markup(self.markup(h.markdown));
        to_value(Hover {
            contents,
            range: Some(range),
        })
    }

    fn completion(&mut self, p: Value) -> Answer {
        let p: lsp_types::CompletionParams = params(p)?;
        let tp = p.text_document_position;
        let snippets = self.caps.snippets;
        let markdown = self.caps.markdown;
        let Some((doc, offset)) = self.doc_at(&tp.text_document.uri, tp.position) else {
            return Ok(Value::Null);
        };
        let items = completion::complete(doc_analysis(doc), &doc.text, offset, snippets);
        let items: Vec<CompletionItem> = items
            .into_iter()
            .enumerate()
            .map(|(i, it)| {
                let kind = match it.kind {
                    ItemKind::Keyword => CompletionItemKind::KEYWORD,
                    ItemKind::Signal => CompletionItemKind::VARIABLE,
                    ItemKind::Spec => CompletionItemKind::CONSTANT,
                    ItemKind::Function => CompletionItemKind::FUNCTION,
                    ItemKind::Field => CompletionItemKind::FIELD,
                    ItemKind::Key => CompletionItemKind::PROPERTY,
                    ItemKind::Value => CompletionItemKind::ENUM_MEMBER,
                    ItemKind::Env => CompletionItemKind::MODULE,
                    ItemKind::Type => CompletionItemKind::TYPE_PARAMETER,
                    ItemKind::Snippet => CompletionItemKind::SNIPPET,
                };
                let (insert_text, format) = match (&it.snippet, snippets) {
                    (Some(s), true) => (Some(s.clone()), Some(InsertTextFormat::SNIPPET)),
                    _ => (None, None),
                };
                let text_edit = it.replace.map(|(s, e)| {
                    CompletionTextEdit::Edit(TextEdit {
                        range: Range::new(
                            doc.index.position(&doc.text, s),
                            doc.index.position(&doc.text, e),
                        ),
                        new_text: it.label.clone(),
                    })
                });
                CompletionItem {
                    label: it.label.clone(),
                    kind: Some(kind),
                    detail: it.detail.clone(),
                    documentation: it.doc.clone().map(|d| {
                        Documentation::MarkupContent(MarkupContent {
                            kind: if markdown {
                                MarkupKind::Markdown
                            } else {
                                MarkupKind::PlainText
                            },
                            value: d,
                        })
                    }),
                    sort_text: Some(format!("{i:04}")),
                    insert_text: if text_edit.is_some() {
                        None
                    } else {
                        insert_text
                    },
                    insert_text_format: if text_edit.is_some() { None } else { format },
                    text_edit,
                    ..Default::default()
                }
            })
            .collect();
        to_value(CompletionResponse::Array(items))
    }

    fn definition(&mut self, p: Value) -> Answer {
        let p: lsp_types::GotoDefinitionParams = params(p)?;
        let tp = p.text_document_position_params;
        let uri = tp.text_document.uri;
        let Some((doc, offset)) = self.doc_at(&uri, tp.position) else {
            return Ok(Value::Null);
        };
        match navigation::definition(&doc_analysis(doc).index, offset) {
            Some(span) => to_value(GotoDefinitionResponse::Scalar(Location::new(
                uri.clone(),
                doc.range(span),
            ))),
            None => Ok(Value::Null),
        }
    }

    fn references(&mut self, p: Value) -> Answer {
        let p: lsp_types::ReferenceParams = params(p)?;
        let tp = p.text_document_position;
        let uri = tp.text_document.uri;
        let Some((doc, offset)) = self.doc_at(&uri, tp.position) else {
            return Ok(Value::Null);
        };
        let spans = navigation::references(
            &doc_analysis(doc).index,
            offset,
            p.context.include_declaration,
        );
        let locs: Vec<Location> = spans
            .into_iter()
            .map(|s| Location::new(uri.clone(), doc.range(s)))
            .collect();
        to_value(locs)
    }

    fn highlight(&mut self, p: Value) -> Answer {
        let p: lsp_types::DocumentHighlightParams = params(p)?;
        let tp = p.text_document_position_params;
        let Some((doc, offset)) = self.doc_at(&tp.text_document.uri, tp.position) else {
            return Ok(Value::Null);
        };
        let ix = &doc_analysis(doc).index;
        let Some((_, d)) = navigation::on_name(ix, offset) else {
            return Ok(Value::Null);
        };
        let decl_span = ix.decls[d].name_span;
        let spans = navigation::references(ix, decl_span.start as usize, true);
        let hs: Vec<DocumentHighlight> = spans
            .into_iter()
            .map(|s| DocumentHighlight {
                range: doc.range(s),
                kind: Some(if s == decl_span {
                    DocumentHighlightKind::WRITE
                } else {
                    DocumentHighlightKind::READ
                }),
            })
            .collect();
        to_value(hs)
    }

    fn symbols(&mut self, p: Value) -> Answer {
        let p: lsp_types::DocumentSymbolParams = params(p)?;
        let uri = p.text_document.uri;
        let hierarchical = self.caps.hierarchical_symbols;
        let Some(doc) = self.docs.get_mut(&uri) else {
            return Ok(Value::Null);
        };
        doc.analysis();
        let outline = symbols::outline(&doc_analysis(doc).file, &doc.text);
        if hierarchical {
            let conv: Vec<DocumentSymbol> = outline.iter().map(|s| doc_symbol(doc, s)).collect();
            to_value(DocumentSymbolResponse::Nested(conv))
        } else {
            let mut flat = Vec::new();
            flat_symbols(doc, &uri, &outline, None, &mut flat);
            to_value(DocumentSymbolResponse::Flat(flat))
        }
    }

    fn formatting(&mut self, p: Value) -> Answer {
        let p: lsp_types::DocumentFormattingParams = params(p)?;
        let Some(doc) = self.docs.get(&p.text_document.uri) else {
            return Ok(Value::Null);
        };
        match stlc_compiler::format::format_source(&doc.text) {
            Ok(out) => to_value(minimal_edit(doc, &out).into_iter().collect::<Vec<_>>()),
            // A half-typed file is left alone; its diagnostics say why.
            Err(stlc_compiler::format::FormatError::Syntax(_)) => Ok(Value::Null),
            Err(e) => Err(Failure::Failed(e.to_string())),
        }
    }

    fn prepare_rename(&mut self, p: Value) -> Answer {
        let p: lsp_types::TextDocumentPositionParams = params(p)?;
        let Some((doc, offset)) = self.doc_at(&p.text_document.uri, p.position) else {
            return Ok(Value::Null);
        };
        match navigation::on_name(&doc_analysis(doc).index, offset) {
            Some((span, _)) => to_value(PrepareRenameResponse::Range(doc.range(span))),
            None => Ok(Value::Null),
        }
    }

    /// The quick fixes ("did you mean") of the diagnostics under the range, each a
    /// `WorkspaceEdit` that replaces the misspelt name.
    // `Uri` caches its parse lazily; it is never mutated through the map's keys.
    #[allow(clippy::mutable_key_type)]
    fn code_action(&mut self, p: Value) -> Answer {
        let p: lsp_types::CodeActionParams = params(p)?;
        let wanted = p.context.only.as_ref().is_none_or(|only| {
            only.iter()
                .any(|k| CodeActionKind::QUICKFIX.as_str().starts_with(k.as_str()))
        });
        let related = self.caps.related_information;
        let uri = p.text_document.uri;
        let Some(doc) = self.docs.get_mut(&uri).filter(|_| wanted) else {
            return to_value(Vec::<CodeActionOrCommand>::new());
        };
        doc.analysis();
        let (start, end) = (doc.offset(p.range.start), doc.offset(p.range.end));
        let diags = &doc_analysis(doc).check.diagnostics;
        let actions: Vec<CodeActionOrCommand> =
            quick_fixes::fixes(diags, &doc.text, start.min(end), start.max(end))
                .into_iter()
                .map(|f| {
                    let d = diagnostics::to_lsp(
                        &diags[f.diagnostic],
                        &uri,
                        &doc.text,
                        &doc.index,
                        related,
                    );
                    let mut changes = HashMap::new();
                    changes.insert(
                        uri.clone(),
                        vec![TextEdit::new(doc.range(f.edit), f.replacement.clone())],
                    );
                    CodeActionOrCommand::CodeAction(CodeAction {
                        title: f.title(),
                        kind: Some(CodeActionKind::QUICKFIX),
                        diagnostics: Some(vec![d]),
                        edit: Some(WorkspaceEdit {
                            changes: Some(changes),
                            ..Default::default()
                        }),
                        is_preferred: Some(true),
                        ..Default::default()
                    })
                })
                .collect();
        to_value(actions)
    }

    // `Uri` caches its parse lazily; it is never mutated through the map's keys.
    #[allow(clippy::mutable_key_type)]
    fn rename(&mut self, p: Value) -> Answer {
        let p: lsp_types::RenameParams = params(p)?;
        let tp = p.text_document_position;
        let uri = tp.text_document.uri;
        let new = p.new_name;
        let lexed = stlc_grammar::lexer::lex(&new).0;
        if !matches!(lexed.as_slice(), [(0, stlc_grammar::Tok::Ident(_), e)] if *e == new.len()) {
            return Err(Failure::Failed(format!(
                "`{new}` is not a valid name (letters, digits and `_`, not a keyword)"
            )));
        }
        let Some((doc, offset)) = self.doc_at(&uri, tp.position) else {
            return Ok(Value::Null);
        };
        let ix = &doc_analysis(doc).index;
        let Some((_, d)) = navigation::on_name(ix, offset) else {
            return Ok(Value::Null);
        };
        let spans = navigation::references(ix, ix.decls[d].name_span.start as usize, true);
        let edits: Vec<TextEdit> = spans
            .into_iter()
            .map(|s| TextEdit::new(doc.range(s), new.clone()))
            .collect();
        let mut changes = HashMap::new();
        changes.insert(uri.clone(), edits);
        to_value(WorkspaceEdit {
            changes: Some(changes),
            ..Default::default()
        })
    }
}

/// The analysis of a document whose analysis was just computed.
fn doc_analysis(doc: &Document) -> &super::analysis::Analysis {
    doc.analysis_ref().expect("analysis computed before use")
}

/// One edit that turns the document's text into `new`: the lines that differ,
/// so that the cursor and folds of the unchanged lines stay put. `None` when equal.
fn minimal_edit(doc: &Document, new: &str) -> Option<TextEdit> {
    let old = doc.text.as_str();
    if old == new {
        return None;
    }
    // Common prefix and suffix, cut back to line starts.
    let prefix = old
        .bytes()
        .zip(new.bytes())
        .take_while(|(a, b)| a == b)
        .count();
    let prefix = old[..prefix].rfind('\n').map_or(0, |i| i + 1);
    let max_suffix = (old.len() - prefix).min(new.len() - prefix);
    let suffix = old
        .bytes()
        .rev()
        .zip(new.bytes().rev())
        .take(max_suffix)
        .take_while(|(a, b)| a == b)
        .count();
    // Keep the suffix starting at a line start in both texts.
    let mut suffix = suffix;
    while suffix > 0 && old.as_bytes()[old.len() - suffix - 1] != b'\n' {
        suffix -= 1;
    }
    let old_end = old.len() - suffix;
    let new_end = new.len() - suffix;
    let range = Range::new(
        doc.index.position(old, prefix),
        doc.index.position(old, old_end),
    );
    Some(TextEdit::new(range, new[prefix..new_end].to_string()))
}

fn symbol_kind(k: symbols::SymbolKind) -> SymbolKind {
    match k {
        symbols::SymbolKind::Task => SymbolKind::MODULE,
        symbols::SymbolKind::Env => SymbolKind::PACKAGE,
        symbols::SymbolKind::Signal => SymbolKind::VARIABLE,
        symbols::SymbolKind::Spec => SymbolKind::FUNCTION,
        symbols::SymbolKind::Block => SymbolKind::STRUCT,
        symbols::SymbolKind::Key => SymbolKind::FIELD,
    }
}

#[allow(deprecated)]
fn doc_symbol(doc: &Document, s: &Symbol) -> DocumentSymbol {
    DocumentSymbol {
        name: s.name.clone(),
        detail: s.detail.clone(),
        kind: symbol_kind(s.kind),
        tags: None,
        deprecated: None,
        range: doc.range(s.span),
        selection_range: doc.range(s.selection),
        children: (!s.children.is_empty())
            .then(|| s.children.iter().map(|c| doc_symbol(doc, c)).collect()),
    }
}

#[allow(deprecated)]
fn flat_symbols(
    doc: &Document,
    uri: &Uri,
    syms: &[Symbol],
    container: Option<&str>,
    out: &mut Vec<SymbolInformation>,
) {
    for s in syms {
        out.push(SymbolInformation {
            name: s.name.clone(),
            kind: symbol_kind(s.kind),
            tags: None,
            deprecated: None,
            location: Location::new(uri.clone(), doc.range(s.span)),
            container_name: container.map(str::to_string),
        });
        flat_symbols(doc, uri, &s.children, Some(&s.name), out);
    }
}

/// Applies `changes` to `text` the way the server does (for tests and benchmarks that
/// keep a client-side copy).
pub fn apply_changes(text: &str, changes: &[TextDocumentContentChangeEvent]) -> String {
    let uri: Uri = "untitled:apply".parse().expect("valid uri");
    let mut d = Document::new(&uri, text.to_string(), 0);
    for c in changes {
        d.apply(c);
    }
    d.text
}
