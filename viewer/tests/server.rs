//! The live server: a websocket client receives the scene, only the viewer's own files
//! are served, and nothing listens beyond the loopback address.

use std::io::{Read, Write};
use std::net::{Ipv4Addr, TcpStream, UdpSocket};

use ambient_viewer::assets::ViewerFiles;
use ambient_viewer::server::{Server, FIRST_PORT, PORT_TRIES};
use ambient_viewer::view::{build_view, ViewScene};
use ambient_viewer::Style;

fn get(port: u16, target: &str) -> (u32, Vec<u8>) {
    let mut s = TcpStream::connect((Ipv4Addr::LOCALHOST, port)).unwrap();
    write!(s, "GET {target} HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n").unwrap();
    let mut buf = Vec::new();
    s.read_to_end(&mut buf).unwrap();
    let head_end = buf.windows(4).position(|w| w == b"\r\n\r\n").unwrap() + 4;
    let head = String::from_utf8_lossy(&buf[..head_end]).to_string();
    let status = head.split_whitespace().nth(1).unwrap().parse().unwrap();
    (status, buf[head_end..].to_vec())
}

#[test]
fn serves_the_scene_over_a_websocket_and_only_the_viewer_files_on_loopback() {
    let maze = ViewScene::Maze(Box::new(ambient_scenes::Maze::default_maze()));
    let commands = build_view(&maze, None, &Style::default()).unwrap();
    let files = ViewerFiles::from_venv().unwrap();
    let index = std::fs::read(files.dir().join("index.html")).unwrap();
    let server = Server::bind(None, &commands, files).unwrap();
    let addr = server.address();
    assert!(addr.ip().is_loopback());
    assert!((FIRST_PORT..FIRST_PORT + PORT_TRIES).contains(&addr.port()));
    let port = addr.port();
    std::thread::spawn(move || server.serve());

    // The page and its script.
    assert_eq!(get(port, "/static/"), (200, index.clone()));
    assert_eq!(get(port, "/"), (200, index));
    let (status, script) = get(port, "/static/main.min.js");
    assert_eq!(status, 200);
    assert!(script.len() > 100_000);
    // Anything else is refused, traversals included.
    for target in [
        "/static/../../../../etc/passwd",
        "/../../etc/passwd",
        "/static/%2e%2e/%2e%2e/etc/passwd",
        "/etc/passwd",
        "/static/main.js",
        "/static/index.html/../../../setup.py",
    ] {
        let (status, body) = get(port, target);
        assert_eq!(status, 404, "{target} was served");
        assert!(!String::from_utf8_lossy(&body).contains("root:"));
    }

    // A websocket client receives every command, in order, byte for byte.
    let stream = TcpStream::connect((Ipv4Addr::LOCALHOST, port)).unwrap();
    let (mut ws, _) = tungstenite::client(format!("ws://127.0.0.1:{port}/"), stream).unwrap();
    for (k, c) in commands.iter().enumerate() {
        match ws.read().unwrap() {
            tungstenite::Message::Binary(b) => {
                assert_eq!(b.as_ref(), c.encode().unwrap().as_slice(), "command {k}")
            }
            other => panic!("command {k}: {other:?}"),
        }
    }

    // Nothing listens on a non-loopback address: the kernel's socket table has the port
    // bound to 127.0.0.1 only…
    let hex_port = format!(":{port:04X}");
    let tcp = std::fs::read_to_string("/proc/net/tcp").unwrap();
    let listening: Vec<&str> = tcp
        .lines()
        .skip(1)
        .filter(|l| l.split_whitespace().nth(3) == Some("0A"))
        .filter_map(|l| l.split_whitespace().nth(1))
        .filter(|local| local.ends_with(&hex_port))
        .collect();
    assert_eq!(listening, vec![format!("0100007F{hex_port}")]);
    let tcp6 = std::fs::read_to_string("/proc/net/tcp6").unwrap_or_default();
    assert!(!tcp6.lines().skip(1).any(|l| {
        let f: Vec<&str> = l.split_whitespace().collect();
        f.get(3) == Some(&"0A") && f.get(1).is_some_and(|a| a.ends_with(&hex_port))
    }));
    // …and a connection to this machine's own outward address is refused.
    let own = UdpSocket::bind((Ipv4Addr::UNSPECIFIED, 0))
        .and_then(|s| s.connect((Ipv4Addr::new(192, 0, 2, 1), 9)).map(|_| s))
        .and_then(|s| s.local_addr())
        .map(|a| a.ip());
    if let Ok(ip) = own {
        if !ip.is_loopback() && !ip.is_unspecified() {
            assert!(TcpStream::connect((ip, port)).is_err(), "reachable on {ip}");
        }
    }
}
