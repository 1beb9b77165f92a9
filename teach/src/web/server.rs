//! The teaching page's HTTP server and its question slot.
//!
//! One server per process ([`serve`]): a `tiny_http` listener on its own
//! thread, which answers every request itself (they are small and quick),
//! and a slot holding the one question waiting for the teacher. The oracle
//! of each world puts its question in the slot ([`Server::ask`]) and waits;
//! a POST of a valid answer fills the slot's answer and wakes it.
//!
//! Every request must carry the run's token (`?token=…` or the header
//! `X-Alfd-Token`), else 403. A body over the limit is 413. Only these
//! routes exist, anything else is 404 (so no path reaches a file):
//!
//! | route | what |
//! |---|---|
//! | `GET /` | the page (HTML with its script and style inline) |
//! | `GET /api/query` | the waiting question: `{"state":"question","id",…}` or `{"state":"waiting"}` |
//! | `GET /api/world` | the current question's world (imagery, names) |
//! | `POST /api/preview` | `{"id","answer"}` → what the answer would be (the grid path of waypoints) or 400 |
//! | `POST /api/answer` | `{"id","answer"}` → 200 accepted, 400 malformed (JSON `error`), 409 not the waiting question |

use serde_json::{Value, json};
use std::any::Any;
use std::io::Read;
use std::net::{IpAddr, SocketAddr};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

/// A question on the page: its domain-specific checks.
pub(crate) trait Question: Send + Sync {
    /// The world the question is about (shown once per world).
    fn world(&self) -> &Arc<WorldData>;
    /// What `answer` would be, for display before it is sent (400 text on error).
    fn preview(&self, answer: &Value) -> Result<Value, String>;
    /// The domain answer of `answer`, or why it is malformed.
    fn check(&self, answer: &Value) -> Result<Box<dyn Any + Send>, String>;
}

/// A world as the page gets it, serialised once.
pub(crate) struct WorldData {
    /// Distinguishes the worlds of one run (the page refetches on change).
    pub id: u64,
    /// The JSON the page receives from `GET /api/world`.
    pub json: String,
}

/// The question waiting for the teacher.
struct Pending {
    id: u64,
    place: String,
    query: Value,
    question: Arc<dyn Question>,
    asked_at: Instant,
    shown_at: Option<Instant>,
}

#[derive(Default)]
struct State {
    next_id: u64,
    pending: Option<Pending>,
    /// The accepted answer of question `id` and the teacher's seconds.
    answer: Option<(u64, Box<dyn Any + Send>, f64)>,
    answered: usize,
}

/// Where and how the server listens; two oracles of one process must agree.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Listen {
    pub ip: IpAddr,
    pub port: u16,
    pub max_body: usize,
}

/// A running teaching server.
pub(crate) struct Server {
    /// The URL to open, with the token.
    pub url: String,
    listen: Listen,
    domain: &'static str,
    state: Mutex<State>,
    answered: Condvar,
    /// Held by the oracle whose question is in the slot: one at a time.
    turn: Mutex<()>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The process's server, started by the first oracle that needs one.
static SERVER: Mutex<Option<Arc<Server>>> = Mutex::new(None);

/// The process's teaching server for `domain`, started on first use with
/// `listen` and `page` (then `true`: just started); later calls must ask for the same.
pub(crate) fn serve(listen: &Listen, domain: &'static str, page: String) -> Result<(Arc<Server>, bool), String> {
    let mut slot = lock(&SERVER);
    if let Some(s) = slot.as_ref() {
        if s.listen != *listen || s.domain != domain {
            return Err(format!(
                "this process already serves a {} teaching page at {}:{}; one page per process",
                s.domain, s.listen.ip, s.listen.port
            ));
        }
        return Ok((Arc::clone(s), false));
    }
    let http = tiny_http::Server::http(SocketAddr::new(listen.ip, listen.port))
        .map_err(|e| format!("cannot listen on {}:{}: {e}", listen.ip, listen.port))?;
    let port = http.server_addr().to_ip().map(|a| a.port()).unwrap_or(listen.port);
    let token = token();
    let host = match listen.ip {
        IpAddr::V6(ip) => format!("[{ip}]"),
        IpAddr::V4(ip) if ip.is_unspecified() => "127.0.0.1".to_string(),
        IpAddr::V4(ip) => ip.to_string(),
    };
    let server = Arc::new(Server {
        url: format!("http://{host}:{port}/?token={token}"),
        listen: listen.clone(),
        domain,
        state: Mutex::new(State::default()),
        answered: Condvar::new(),
        turn: Mutex::new(()),
    });
    let s = Arc::clone(&server);
    std::thread::Builder::new()
        .name("alfd-web-teacher".into())
        .spawn(move || {
            for request in http.incoming_requests() {
                s.handle(request, &token, &page);
            }
        })
        .map_err(|e| format!("cannot start the server thread: {e}"))?;
    *slot = Some(Arc::clone(&server));
    Ok((server, true))
}

/// 128 random bits from the operating system, in hex. Never from the
/// experiment's seed streams: the token must not be predictable, and the
/// run's outputs must not depend on it.
fn token() -> String {
    let mut bytes = [0u8; 16];
    match std::fs::File::open("/dev/urandom").and_then(|mut f| f.read_exact(&mut bytes)) {
        Ok(()) => {}
        Err(_) => {
            // no /dev/urandom (Windows): std's hasher keys come from the OS
            use std::hash::{BuildHasher, Hasher};
            for chunk in bytes.chunks_mut(8) {
                let mut h = std::collections::hash_map::RandomState::new().build_hasher();
                h.write_u128(Instant::now().elapsed().as_nanos());
                chunk.copy_from_slice(&h.finish().to_le_bytes()[..chunk.len()]);
            }
        }
    }
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Compares without stopping at the first difference.
fn same(a: &str, b: &str) -> bool {
    a.len() == b.len() && a.bytes().zip(b.bytes()).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

type Reply = tiny_http::Response<std::io::Cursor<Vec<u8>>>;

fn reply(code: u16, content_type: &str, body: Vec<u8>) -> Reply {
    let mut r = tiny_http::Response::from_data(body).with_status_code(code);
    for (k, v) in [
        ("Content-Type", content_type),
        ("Cache-Control", "no-store"),
        ("X-Content-Type-Options", "nosniff"),
        ("Referrer-Policy", "no-referrer"),
        ("X-Frame-Options", "DENY"),
        (
            "Content-Security-Policy",
            "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; img-src data:; connect-src 'self'",
        ),
    ] {
        if let Ok(h) = tiny_http::Header::from_bytes(k.as_bytes(), v.as_bytes()) {
            r.add_header(h);
        }
    }
    r
}

fn json_reply(code: u16, v: &Value) -> Reply {
    reply(code, "application/json", v.to_string().into_bytes())
}

fn error(code: u16, message: impl Into<String>) -> Reply {
    json_reply(code, &json!({ "error": message.into() }))
}

impl Server {
    fn handle(&self, mut request: tiny_http::Request, token: &str, page: &str) {
        let response = self.route(&mut request, token, page);
        // a client that went away is no concern of the run
        let _ = request.respond(response);
    }

    fn route(&self, request: &mut tiny_http::Request, token: &str, page: &str) -> Reply {
        let url = request.url().to_string();
        let (path, query) = url.split_once('?').unwrap_or((&url, ""));
        let by_query = query.split('&').filter_map(|kv| kv.strip_prefix("token=")).any(|t| same(t, token));
        let by_header =
            request.headers().iter().any(|h| h.field.equiv("X-Alfd-Token") && same(h.value.as_str(), token));
        if !(by_query || by_header) {
            return error(403, "missing or wrong token: open the URL that `alfd run` printed");
        }
        let max = self.listen.max_body;
        if request.body_length().is_some_and(|n| n > max) {
            return error(413, format!("request body over the limit of {max} bytes (param max_body_kb)"));
        }
        let mut body = Vec::new();
        if request.as_reader().take(max as u64 + 1).read_to_end(&mut body).is_err() {
            return error(400, "cannot read the request body");
        }
        if body.len() > max {
            return error(413, format!("request body over the limit of {max} bytes (param max_body_kb)"));
        }
        use tiny_http::Method::{Get, Post};
        match (request.method(), path) {
            (Get, "/") => reply(200, "text/html; charset=utf-8", page.as_bytes().to_vec()),
            (Get, "/api/query") => json_reply(200, &self.current()),
            (Get, "/api/world") => match lock(&self.state).pending.as_ref() {
                Some(p) => reply(200, "application/json", p.question.world().json.as_bytes().to_vec()),
                None => error(409, "no question is waiting"),
            },
            (Post, "/api/preview") => self.post(&body, false),
            (Post, "/api/answer") => self.post(&body, true),
            _ => error(404, format!("no such page: {path}")),
        }
    }

    /// The waiting question for the page, marked as shown.
    fn current(&self) -> Value {
        let mut st = lock(&self.state);
        let answered = st.answered;
        match st.pending.as_mut() {
            Some(p) => {
                p.shown_at.get_or_insert_with(Instant::now);
                json!({
                    "state": "question",
                    "domain": self.domain,
                    "id": p.id,
                    "place": p.place,
                    "world": p.question.world().id,
                    "query": p.query,
                    "answered": answered,
                })
            }
            None => json!({ "state": "waiting", "domain": self.domain, "answered": answered }),
        }
    }

    fn post(&self, body: &[u8], accept: bool) -> Reply {
        let v: Value = match serde_json::from_slice(body) {
            Ok(v) => v,
            Err(e) => return error(400, format!("the body is not JSON: {e}")),
        };
        let Some(id) = v.get("id").and_then(Value::as_u64) else {
            return error(400, "field `id`: missing or not a question number");
        };
        let Some(answer) = v.get("answer") else {
            return error(400, "field `answer`: missing");
        };
        let mut st = lock(&self.state);
        let Some(p) = st.pending.as_ref().filter(|p| p.id == id) else {
            let now = st.pending.as_ref().map_or("none".to_string(), |p| p.id.to_string());
            return error(409, format!("question {id} is not the one waiting (waiting: {now})"));
        };
        if !accept {
            return match p.question.preview(answer) {
                Ok(v) => json_reply(200, &v),
                Err(m) => error(400, m),
            };
        }
        match p.question.check(answer) {
            Ok(a) => {
                let took = p.shown_at.unwrap_or(p.asked_at).elapsed();
                // milliseconds: a person's time has no more precision
                let seconds = took.as_millis() as f64 / 1000.0;
                st.pending = None;
                st.answer = Some((id, a, seconds));
                st.answered += 1;
                self.answered.notify_all();
                json_reply(200, &json!({ "ok": true, "id": id, "teacher_seconds": seconds }))
            }
            Err(m) => error(400, m),
        }
    }

    /// Puts `question` on the page and waits for its answer (at most
    /// `timeout`, when given): the answer and the teacher's seconds.
    pub(crate) fn ask(
        &self,
        question: Arc<dyn Question>,
        query: Value,
        place: String,
        timeout: Option<Duration>,
    ) -> Result<(Box<dyn Any + Send>, f64), String> {
        let _turn = lock(&self.turn);
        let mut st = lock(&self.state);
        let id = st.next_id;
        st.next_id += 1;
        let asked_at = Instant::now();
        st.pending = Some(Pending { id, place, query, question, asked_at, shown_at: None });
        loop {
            if st.answer.as_ref().is_some_and(|a| a.0 == id)
                && let Some((_, answer, seconds)) = st.answer.take()
            {
                return Ok((answer, seconds));
            }
            st = match timeout {
                None => self.answered.wait(st).unwrap_or_else(PoisonError::into_inner),
                Some(t) => {
                    let left = t.saturating_sub(asked_at.elapsed());
                    if left.is_zero() {
                        st.pending = None;
                        return Err(format!("no answer within timeout_s = {} s", t.as_secs_f64()));
                    }
                    self.answered.wait_timeout(st, left).unwrap_or_else(PoisonError::into_inner).0
                }
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_are_long_and_differ() {
        let (a, b) = (token(), token());
        assert_eq!(a.len(), 32);
        assert_ne!(a, b);
        assert!(same(&a, &a) && !same(&a, &b) && !same(&a, ""));
    }
}
