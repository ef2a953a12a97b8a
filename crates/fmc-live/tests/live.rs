//! The live view through a WebSocket client that is not the server's code (tungstenite's
//! client): the subprotocol, `serverInfo` and `advertise`, `messageData` frames of the
//! subscribed channels only, the run's end and a clean close; malformed messages answered
//! with a `status` error; the connection cap; a slow client dropped and counted; the loop's
//! side never allocating.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use fmc_live::{LiveConfig, LiveServer, OP_MESSAGE_DATA, SUBPROTOCOL};
use fmc_record::{CycleSample, RunInfo};
use serde_json::{Value, json};
use tungstenite::client::IntoClientRequest;
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::{Message, WebSocket};

#[global_allocator]
static GLOBAL: fmc_testkit::CountingAllocator = fmc_testkit::CountingAllocator;

type Ws = WebSocket<TcpStream>;

fn info() -> RunInfo {
    RunInfo {
        task: "surface-following".into(),
        backend: "sim".into(),
        phases: vec!["approach".into(), "follow".into()],
        rate_hz: 50.0,
    }
}

fn server(config: impl FnOnce(&mut LiveConfig)) -> LiveServer {
    let mut c = LiveConfig::new("127.0.0.1:0".parse().unwrap());
    config(&mut c);
    LiveServer::start(&c, &info()).unwrap()
}

fn sample(k: u64) -> CycleSample {
    let mut s = CycleSample::new(k, k as f64 * 0.02);
    s.wrench = [0.1, -0.2, k as f64 * 0.5, 0.0, 0.01, -0.01];
    s.position_m = [0.28, 0.0, -0.23];
    s.reference_n = 10.0;
    s
}

fn stream(addr: SocketAddr) -> TcpStream {
    let s = TcpStream::connect_timeout(&addr, Duration::from_secs(5)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    s
}

fn connect(addr: SocketAddr) -> Ws {
    let mut req = format!("ws://{addr}/").into_client_request().unwrap();
    req.headers_mut()
        .insert("Sec-WebSocket-Protocol", SUBPROTOCOL.parse().unwrap());
    let (ws, resp) = tungstenite::client(req, stream(addr)).unwrap();
    assert_eq!(resp.headers()["Sec-WebSocket-Protocol"], SUBPROTOCOL);
    ws
}

/// The next text message, as JSON.
fn text(ws: &mut Ws) -> Value {
    loop {
        match ws.read().unwrap() {
            Message::Text(t) => return serde_json::from_str(t.as_str()).unwrap(),
            Message::Binary(b) => panic!("expected a text message, got {} bytes", b.len()),
            _ => {}
        }
    }
}

/// The next binary message: (opcode, subscription id, time ns, payload JSON).
fn frame(ws: &mut Ws) -> (u8, u32, u64, Value) {
    loop {
        match ws.read().unwrap() {
            Message::Binary(b) => {
                assert!(b.len() > 13, "{} bytes", b.len());
                let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
                let t = u64::from_le_bytes(b[5..13].try_into().unwrap());
                return (b[0], sub, t, serde_json::from_slice(&b[13..]).unwrap());
            }
            Message::Text(t) => panic!("expected a binary message, got {t}"),
            _ => {}
        }
    }
}

/// Reads `serverInfo` and `advertise`; the channel ids by topic.
fn greeting(ws: &mut Ws) -> std::collections::BTreeMap<String, u64> {
    let info = text(ws);
    assert_eq!(info["op"], "serverInfo");
    assert_eq!(info["capabilities"], json!([]));
    assert_eq!(info["metadata"]["task"], "surface-following");
    assert!(info["sessionId"].is_string());
    let adv = text(ws);
    assert_eq!(adv["op"], "advertise");
    let chans = adv["channels"].as_array().unwrap();
    assert_eq!(chans.len(), fmc_record::CHANNELS.len());
    chans
        .iter()
        .map(|c| {
            assert_eq!(c["encoding"], "json");
            assert_eq!(c["schemaEncoding"], "jsonschema");
            let topic = c["topic"].as_str().unwrap();
            let t = fmc_record::CHANNELS
                .iter()
                .find(|t| t.topic == topic)
                .unwrap();
            assert_eq!(c["schemaName"], t.schema_name);
            assert_eq!(c["schema"], t.schema);
            (topic.to_string(), c["id"].as_u64().unwrap())
        })
        .collect()
}

fn send(ws: &mut Ws, v: Value) {
    ws.send(Message::text(v.to_string())).unwrap();
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
}

/// Reads until the server closes; the close frame's code.
fn until_closed(ws: &mut Ws) -> Option<CloseCode> {
    let mut code = None;
    loop {
        match ws.read() {
            Ok(Message::Close(f)) => code = f.map(|f| f.code),
            Ok(Message::Binary(b)) => panic!("a frame after the end: {} bytes", b.len()),
            Ok(_) => {}
            Err(_) => return code,
        }
    }
}

#[test]
fn subscribed_channels_are_served_and_others_are_not() {
    let live = server(|_| {});
    let mut ws = connect(live.local_addr());
    let ids = greeting(&mut ws);
    send(
        &mut ws,
        json!({"op": "subscribe", "subscriptions": [{"id": 42, "channelId": ids["/fmc/wrench"]}]}),
    );
    assert!(live.wait_for_subscriber(Duration::from_secs(5)));
    let t0 = now_ns();
    for k in 0..20 {
        live.publish(&sample(k));
    }
    let mut last_t = 0;
    for k in 0..20u64 {
        let (op, sub, t, v) = frame(&mut ws);
        assert_eq!((op, sub), (OP_MESSAGE_DATA, 42));
        assert_eq!(v["cycle"], k);
        assert_eq!(v["frame"], "base_aligned");
        for key in ["fx_N", "fy_N", "fz_N", "tx_Nm", "ty_Nm", "tz_Nm", "t_s"] {
            assert!(v.get(key).is_some(), "{key} missing: {v}");
        }
        assert_eq!(v["fz_N"].as_f64(), Some(k as f64 * 0.5));
        // Receive times: Unix time, 20 ms apart as the run's time.
        assert!(t.abs_diff(t0) < 60_000_000_000, "{t} vs {t0}");
        if k > 0 {
            assert_eq!(t - last_t, 20_000_000);
        }
        last_t = t;
    }
    // Off /fmc/wrench, onto the run's end: nothing more until the end message.
    send(
        &mut ws,
        json!({"op": "unsubscribe", "subscriptionIds": [42]}),
    );
    send(
        &mut ws,
        json!({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": ids["/fmc/run"]}]}),
    );
    std::thread::sleep(Duration::from_millis(300));
    for k in 20..30 {
        live.publish(&sample(k));
    }
    let summary = live.finish(Some("force-limit")).unwrap();
    let (op, sub, _, v) = frame(&mut ws);
    assert_eq!((op, sub), (OP_MESSAGE_DATA, 7));
    assert_eq!(
        v,
        json!({"cycles": 30, "dropped": 0, "stopped": "force-limit"})
    );
    assert_eq!(until_closed(&mut ws), Some(CloseCode::Normal));
    assert_eq!(summary.cycles, 30);
    assert_eq!(summary.clients, 1);
    assert_eq!(summary.messages_sent, 21);
    assert_eq!(summary.queue_dropped, 0);
}

#[test]
fn malformed_messages_get_a_status_error_and_the_server_goes_on() {
    let live = server(|_| {});
    let addr = live.local_addr();
    // Without the subprotocol: refused at the handshake.
    let req = format!("ws://{addr}/").into_client_request().unwrap();
    match tungstenite::client(req, stream(addr)) {
        Err(tungstenite::HandshakeError::Failure(tungstenite::Error::Http(r))) => {
            assert_eq!(r.status(), 400)
        }
        other => panic!(
            "a client without {SUBPROTOCOL} was served: {:?}",
            other.is_ok()
        ),
    }
    let mut ws = connect(addr);
    let ids = greeting(&mut ws);
    for bad in [
        "not json".to_string(),
        "[]".into(),
        json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 999}]}).to_string(),
        json!({"op": "subscribe", "subscriptions": "all"}).to_string(),
        json!({"op": "unsubscribe", "subscriptionIds": [-3]}).to_string(),
        json!({"op": "setParameters", "parameters": []}).to_string(),
    ] {
        ws.send(Message::text(bad.clone())).unwrap();
        let s = text(&mut ws);
        assert_eq!(s["op"], "status", "{bad}");
        assert_eq!(s["level"], 2, "{bad}: {s}");
        assert!(s["message"].as_str().is_some_and(|m| !m.is_empty()));
    }
    ws.send(Message::binary(vec![1u8, 0, 0, 0, 0, b'x']))
        .unwrap();
    assert_eq!(text(&mut ws)["level"], 2);
    // A subscription id used twice.
    let sub = |id: u64, topic: &str| json!({"op": "subscribe", "subscriptions": [{"id": id, "channelId": ids[topic]}]});
    send(&mut ws, sub(5, "/fmc/control"));
    send(&mut ws, sub(5, "/fmc/pose"));
    let s = text(&mut ws);
    assert_eq!(
        (s["op"].as_str(), s["level"].as_u64()),
        (Some("status"), Some(2))
    );
    assert!(s["message"].as_str().unwrap().contains("in use"), "{s}");
    // Still serving.
    live.publish(&sample(3));
    let (op, id, _, v) = frame(&mut ws);
    assert_eq!((op, id), (OP_MESSAGE_DATA, 5));
    assert_eq!(v["reference_N"], 10.0);
    assert_eq!(v["phase_name"], "approach");
    live.finish(None).unwrap();
    assert_eq!(until_closed(&mut ws), Some(CloseCode::Normal));
}

#[test]
fn a_run_that_fails_sends_no_end_and_closes_going_away() {
    let live = server(|_| {});
    let mut ws = connect(live.local_addr());
    let ids = greeting(&mut ws);
    send(
        &mut ws,
        json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": ids["/fmc/run"]}]}),
    );
    assert!(live.wait_for_subscriber(Duration::from_secs(5)));
    live.publish(&sample(0));
    drop(live);
    assert_eq!(until_closed(&mut ws), Some(CloseCode::Away));
}

#[test]
fn one_client_past_the_cap_is_told_and_closed() {
    let live = server(|c| c.max_clients = 2);
    let addr = live.local_addr();
    let mut a = connect(addr);
    greeting(&mut a);
    let mut b = connect(addr);
    greeting(&mut b);
    let mut c = connect(addr);
    assert_eq!(text(&mut c)["op"], "serverInfo");
    let s = text(&mut c);
    assert_eq!(
        (s["op"].as_str(), s["level"].as_u64()),
        (Some("status"), Some(2))
    );
    assert!(s["message"].as_str().unwrap().contains("at most 2"), "{s}");
    assert_eq!(until_closed(&mut c), Some(CloseCode::Again));
    // One leaves: a new client is served.
    a.close(None).unwrap();
    let _ = until_closed(&mut a);
    let t0 = Instant::now();
    while live.clients() > 1 {
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "the client that left still counts"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let mut d = connect(addr);
    greeting(&mut d);
    let summary = live.finish(None).unwrap();
    assert_eq!((summary.clients, summary.refused), (3, 1));
    assert_eq!(until_closed(&mut b), Some(CloseCode::Normal));
    assert_eq!(until_closed(&mut d), Some(CloseCode::Normal));
}

#[test]
fn a_client_that_reads_nothing_is_dropped_and_counted_not_waited_for() {
    let live = server(|c| {
        c.client_buffer = 64 << 10;
        c.write_timeout = Duration::from_millis(300);
        c.queue = 1024;
    });
    let mut ws = connect(live.local_addr());
    let ids = greeting(&mut ws);
    let subs: Vec<Value> = ids
        .values()
        .enumerate()
        .map(|(i, id)| json!({"id": i, "channelId": id}))
        .collect();
    send(&mut ws, json!({"op": "subscribe", "subscriptions": subs}));
    assert!(live.wait_for_subscriber(Duration::from_secs(5)));
    // The client now reads nothing: its socket fills, its frames are dropped, then it is
    // disconnected. The loop's side never waits.
    let t0 = Instant::now();
    let mut k = 0;
    let mut slowest = Duration::ZERO;
    while live.clients() > 0 {
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "a stalled client is still served"
        );
        let t = Instant::now();
        for _ in 0..100 {
            live.publish(&sample(k));
            k += 1;
        }
        slowest = slowest.max(t.elapsed());
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(
        slowest < Duration::from_millis(100),
        "publishing took {slowest:?}"
    );
    let summary = live.finish(None).unwrap();
    assert!(summary.messages_dropped > 0, "{summary:?}");
    assert_eq!(summary.cycles + summary.queue_dropped, k);
    drop(ws);
}

#[test]
fn publishing_a_cycle_never_allocates_on_the_loops_thread() {
    fmc_testkit::assert_counting();
    let live = server(|c| c.queue = 4096);
    let mut ws = connect(live.local_addr());
    let ids = greeting(&mut ws);
    send(
        &mut ws,
        json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": ids["/fmc/wrench"]}]}),
    );
    assert!(live.wait_for_subscriber(Duration::from_secs(5)));
    let s = sample(3);
    let n = fmc_testkit::allocations_in(|| {
        for _ in 0..2000 {
            live.publish(&s);
        }
    });
    assert_eq!(n, 0, "publish() allocated");
    let summary = live.finish(None).unwrap();
    assert_eq!(summary.cycles + summary.queue_dropped, 2000);
}
