//! The live viewer: meshcat's browser files over HTTP and the scene over a websocket, on
//! one loopback port.
//!
//! Bound to 127.0.0.1 only. `GET /` (or `/static/`) is meshcat's page, which connects back
//! to `ws://127.0.0.1:<port>/` and receives every command; the only other paths served
//! are the viewer's own files ([`crate::assets::VIEWER_FILES`]), each under `/` or
//! `/static/`. Everything else is 404. Every new page load receives the scene again.

use std::io::{Read, Write};
use std::net::{Ipv4Addr, SocketAddr, TcpListener, TcpStream};
use std::sync::Arc;

use crate::assets::ViewerFiles;
use crate::error::{Result, ViewerError};
use crate::protocol::Command;

/// The first port tried when none is asked for (meshcat-python's default).
pub const FIRST_PORT: u16 = 7000;
/// How many ports upward from [`FIRST_PORT`] are tried.
pub const PORT_TRIES: u16 = 100;
/// The longest request head read (bytes).
const MAX_HEAD: usize = 16 * 1024;
/// How long a client may take to send its request head.
const HEAD_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(10);

/// A bound, not yet serving, viewer.
pub struct Server {
    listener: TcpListener,
    frames: Arc<Vec<Vec<u8>>>,
    files: Arc<ViewerFiles>,
}

impl Server {
    /// Binds 127.0.0.1:`port`, or with `None` the first free port from 7000 upward, and
    /// encodes `commands` once.
    pub fn bind(port: Option<u16>, commands: &[Command], files: ViewerFiles) -> Result<Self> {
        let listener = match port {
            Some(p) => TcpListener::bind((Ipv4Addr::LOCALHOST, p))
                .map_err(|e| ViewerError::argument("--port", p, e))?,
            None => (FIRST_PORT..FIRST_PORT + PORT_TRIES)
                .find_map(|p| TcpListener::bind((Ipv4Addr::LOCALHOST, p)).ok())
                .ok_or_else(|| {
                    ViewerError::argument(
                        "--port",
                        format!("{FIRST_PORT}-{}", FIRST_PORT + PORT_TRIES - 1),
                        "no free port on 127.0.0.1",
                    )
                })?,
        };
        let mut frames = Vec::with_capacity(commands.len());
        for c in commands {
            frames.push(c.encode()?);
        }
        Ok(Self {
            listener,
            frames: Arc::new(frames),
            files: Arc::new(files),
        })
    }

    /// The bound address (always 127.0.0.1).
    pub fn address(&self) -> SocketAddr {
        self.listener
            .local_addr()
            .expect("a bound listener has an address")
    }

    /// The page's URL.
    pub fn url(&self) -> String {
        format!("http://{}/static/", self.address())
    }

    /// Serves until the process ends (Ctrl-C), one thread per connection.
    pub fn serve(self) -> Result<()> {
        for stream in self.listener.incoming() {
            let Ok(stream) = stream else { continue };
            let (frames, files) = (self.frames.clone(), self.files.clone());
            std::thread::spawn(move || {
                // A client that goes away mid-request is its own business.
                let _ = handle(stream, &frames, &files);
            });
        }
        Ok(())
    }
}

/// Peeks the request head without consuming it (a websocket upgrade reads it itself).
fn peek_head(stream: &TcpStream) -> std::io::Result<String> {
    let mut buf = vec![0u8; MAX_HEAD];
    let started = std::time::Instant::now();
    loop {
        let n = stream.peek(&mut buf)?;
        let text = String::from_utf8_lossy(&buf[..n]).to_string();
        if text.contains("\r\n\r\n") || n == 0 || n == MAX_HEAD {
            return Ok(text);
        }
        // peek returns at once while a partial head waits: bound the wait here too.
        if started.elapsed() > HEAD_TIMEOUT {
            return Err(std::io::ErrorKind::TimedOut.into());
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

fn handle(mut stream: TcpStream, frames: &[Vec<u8>], files: &ViewerFiles) -> std::io::Result<()> {
    // A client that never finishes its request head releases its thread.
    stream.set_read_timeout(Some(HEAD_TIMEOUT))?;
    let head = peek_head(&stream)?;
    let upgrade = head.lines().any(|l| {
        let l = l.to_ascii_lowercase();
        l.starts_with("upgrade:") && l.contains("websocket")
    });
    if upgrade {
        let mut ws = tungstenite::accept(stream).map_err(std::io::Error::other)?;
        // An open page stays connected as long as it likes.
        ws.get_ref().set_read_timeout(None)?;
        for f in frames {
            ws.send(tungstenite::Message::Binary(f.clone().into()))
                .map_err(std::io::Error::other)?;
        }
        // Keep the socket open (the page shows a disconnect otherwise) until it closes.
        while ws.read().is_ok() {}
        return Ok(());
    }
    // Consume the head, then answer.
    let end = head.find("\r\n\r\n").map(|i| i + 4).unwrap_or(head.len());
    let mut sink = vec![0u8; end];
    stream.read_exact(&mut sink)?;
    let mut parts = head.split_whitespace();
    let (method, target) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    let path = target.split('?').next().unwrap_or("");
    let name = match path {
        "/" | "/static" | "/static/" => Some("index.html"),
        p => p.strip_prefix("/static/").or_else(|| p.strip_prefix('/')),
    };
    let found = if method == "GET" || method == "HEAD" {
        name.and_then(|n| files.read(n))
    } else {
        None
    };
    match found {
        Some((body, kind)) => {
            write!(
                stream,
                "HTTP/1.1 200 OK\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
                body.len()
            )?;
            if method == "GET" {
                stream.write_all(&body)?;
            }
        }
        None => {
            let body = b"not found: this server serves only meshcat's viewer files\n";
            write!(
                stream,
                "HTTP/1.1 404 Not Found\r\nContent-Type: text/plain\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
                body.len()
            )?;
            stream.write_all(body)?;
        }
    }
    stream.flush()
}
