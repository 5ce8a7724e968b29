//! One message body checked against JSON-RPC 2.0 as the protocol uses it: a single
//! object that is a request (`id` and `method`), a notification (`method`) or a response
//! (`id` and `result` or `error`). Whatever fails gets the reply JSON-RPC prescribes:
//! -32700 for a body that is not JSON (or not UTF-8), -32600 for JSON that is not a
//! message, with the message's `id` when it has a usable one and `null` otherwise.

use lsp_server::{ErrorCode, Message, Notification, Request, RequestId, Response};
use serde_json::{json, Map, Value};

/// Why a body is not a message, and what to answer.
#[derive(Debug, Clone, PartialEq)]
pub struct Rejection {
    pub code: i32,
    pub message: String,
    /// The id to answer with (`null` when the message has none that can be trusted).
    pub id: Value,
    /// False for a malformed response: JSON-RPC answers requests, never responses.
    pub reply: bool,
}

fn reject(code: ErrorCode, message: String, id: Value) -> Rejection {
    Rejection {
        code: code as i32,
        message,
        id,
        reply: true,
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// The message in `body`, or why it is not one.
pub fn decode(body: &[u8]) -> Result<Message, Rejection> {
    let text = std::str::from_utf8(body).map_err(|e| {
        reject(
            ErrorCode::ParseError,
            format!(
                "the message is not valid UTF-8 (at byte {})",
                e.valid_up_to()
            ),
            Value::Null,
        )
    })?;
    let value: Value = serde_json::from_str(text).map_err(|e| {
        reject(
            ErrorCode::ParseError,
            format!("the message is not JSON: {e}"),
            Value::Null,
        )
    })?;
    let obj = match value {
        Value::Object(obj) => obj,
        Value::Array(_) => {
            return Err(reject(
                ErrorCode::InvalidRequest,
                "batches (a JSON array of messages) are not part of the Language Server \
                 Protocol: send one message per frame"
                    .into(),
                Value::Null,
            ))
        }
        other => {
            return Err(reject(
                ErrorCode::InvalidRequest,
                format!("a message is a JSON object, not {}", kind(&other)),
                Value::Null,
            ))
        }
    };
    let id = request_id(&obj);
    // The id to answer with: the message's own when it is usable.
    let answer_id = match &id {
        Ok(Some(_)) => obj["id"].clone(),
        _ => Value::Null,
    };
    if let Some(v) = obj.get("jsonrpc") {
        if v != "2.0" {
            return Err(reject(
                ErrorCode::InvalidRequest,
                format!("`jsonrpc` must be \"2.0\", not {v}"),
                answer_id,
            ));
        }
    }
    match obj.get("method") {
        Some(Value::String(method)) => {
            let params = obj.get("params").cloned().unwrap_or(Value::Null);
            if !matches!(params, Value::Object(_) | Value::Array(_) | Value::Null) {
                return Err(reject(
                    ErrorCode::InvalidRequest,
                    format!(
                        "`params` of `{method}` must be an object or an array, not {}",
                        kind(&params)
                    ),
                    answer_id,
                ));
            }
            match id {
                Ok(Some(id)) => Ok(Message::Request(Request {
                    id,
                    method: method.clone(),
                    params,
                })),
                Ok(None) => Ok(Message::Notification(Notification {
                    method: method.clone(),
                    params,
                })),
                Err(r) => Err(r),
            }
        }
        Some(other) => Err(reject(
            ErrorCode::InvalidRequest,
            format!("`method` must be a string, not {}", kind(other)),
            answer_id,
        )),
        None if obj.contains_key("result") || obj.contains_key("error") => {
            let why = match id {
                Ok(Some(_)) => match serde_json::from_value::<Response>(Value::Object(obj)) {
                    Ok(r) => return Ok(Message::Response(r)),
                    Err(e) => format!("a malformed response: {e}"),
                },
                Ok(None) => "a response without an `id`".to_string(),
                Err(r) => format!("a response whose {}", r.message),
            };
            Err(Rejection {
                reply: false,
                ..reject(ErrorCode::InvalidRequest, why, Value::Null)
            })
        }
        None => Err(reject(
            ErrorCode::InvalidRequest,
            "a message needs a `method` (a request or a notification) or a `result` or \
             `error` (a response)"
                .into(),
            answer_id,
        )),
    }
}

/// The message's id: `None` when it has none, an error when it has one the protocol
/// does not allow (ids are 32-bit integers or strings).
fn request_id(obj: &Map<String, Value>) -> Result<Option<RequestId>, Rejection> {
    match obj.get("id") {
        None => Ok(None),
        Some(Value::String(s)) => Ok(Some(RequestId::from(s.clone()))),
        Some(Value::Number(n)) => match n.as_i64().and_then(|i| i32::try_from(i).ok()) {
            Some(i) => Ok(Some(RequestId::from(i))),
            None => Err(reject(
                ErrorCode::InvalidRequest,
                format!("`id` {n} is not a 32-bit integer"),
                // An integer id is answered as sent, so the client can match it.
                if n.is_i64() || n.is_u64() {
                    Value::Number(n.clone())
                } else {
                    Value::Null
                },
            )),
        },
        Some(other) => Err(reject(
            ErrorCode::InvalidRequest,
            format!("`id` must be an integer or a string, not {}", kind(other)),
            Value::Null,
        )),
    }
}

/// The id to answer a body with when its frame was wrong: its own id when the body is
/// a request, `null` otherwise.
pub fn id_of(body: &[u8]) -> Value {
    match decode(body) {
        Ok(Message::Request(r)) => serde_json::to_value(r.id).unwrap_or(Value::Null),
        Err(r) => r.id,
        Ok(_) => Value::Null,
    }
}

/// The body of an error response.
pub fn error_response(id: &Value, code: i32, message: &str) -> String {
    json!({ "jsonrpc": "2.0", "id": id, "error": { "code": code, "message": message } }).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rejected(body: &str) -> Rejection {
        decode(body.as_bytes()).expect_err(body)
    }

    #[test]
    fn messages() {
        let m = decode(br#"{"jsonrpc":"2.0","id":3,"method":"shutdown"}"#).unwrap();
        assert!(matches!(m, Message::Request(r) if r.id == 3.into() && r.params.is_null()));
        let m = decode(br#"{"id":"a","method":"m","params":[1]}"#).unwrap();
        assert!(matches!(m, Message::Request(r) if r.id == "a".to_string().into()));
        let m = decode(br#"{"jsonrpc":"2.0","method":"exit"}"#).unwrap();
        assert!(matches!(m, Message::Notification(n) if n.method == "exit"));
        let m = decode(br#"{"jsonrpc":"2.0","id":7,"result":null}"#).unwrap();
        assert!(matches!(m, Message::Response(_)));
    }

    #[test]
    fn not_json() {
        for body in ["{not json", "", "{\"a\":", "[[[[[[[["] {
            let r = rejected(body);
            assert_eq!((r.code, r.id), (-32700, Value::Null), "{body}");
        }
        let r = decode(b"{\"method\":\"x\",\"params\":\"\xff\"}").unwrap_err();
        assert_eq!(r.code, -32700);
        assert!(r.message.contains("UTF-8 (at byte 24)"), "{}", r.message);
        // Deep nesting is a parse error, not a stack overflow.
        let deep = "[".repeat(100_000);
        assert_eq!(rejected(&deep).code, -32700);
    }

    #[test]
    fn not_messages() {
        for (body, id) in [
            ("{}", Value::Null),
            ("[]", Value::Null),
            (r#"[{"id":1,"method":"shutdown"}]"#, Value::Null),
            ("5", Value::Null),
            ("null", Value::Null),
            (r#"{"id":{"a":1},"method":"shutdown"}"#, Value::Null),
            (r#"{"id":[1],"method":"shutdown"}"#, Value::Null),
            (r#"{"id":null,"method":"shutdown"}"#, Value::Null),
            (r#"{"id":1.5,"method":"shutdown"}"#, Value::Null),
            (r#"{"id":true,"method":"shutdown"}"#, Value::Null),
            (r#"{"id":4294967296,"method":"x"}"#, json!(4294967296u64)),
            (r#"{"id":4,"method":7}"#, json!(4)),
            (r#"{"id":4}"#, json!(4)),
            (r#"{"id":"s","method":"m","params":3}"#, json!("s")),
            (r#"{"jsonrpc":"1.0","id":5,"method":"m"}"#, json!(5)),
        ] {
            let r = rejected(body);
            assert_eq!((r.code, &r.id, r.reply), (-32600, &id, true), "{body}");
        }
        assert!(rejected("[]").message.contains("batches"));
        assert!(rejected(r#"{"id":{},"method":"m"}"#)
            .message
            .contains("`id` must be an integer or a string, not an object"));
    }

    #[test]
    fn malformed_responses_are_not_answered() {
        for body in [
            r#"{"result":1}"#,
            r#"{"id":{},"result":1}"#,
            r#"{"id":1,"error":5}"#,
        ] {
            assert!(!rejected(body).reply, "{body}");
        }
    }

    #[test]
    fn ids_of_broken_frames() {
        assert_eq!(id_of(br#"{"id":9,"method":"m"}"#), json!(9));
        assert_eq!(id_of(br#"{"id":"x","method":"m"}"#), json!("x"));
        assert_eq!(id_of(br#"{"id":9,"meth"#), Value::Null);
        assert_eq!(id_of(br#"{"method":"m"}"#), Value::Null);
    }
}
