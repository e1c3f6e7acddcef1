//! The bridge over TLS: a server with a self-signed certificate (made
//! here with rcgen) serves HTTPS and `wss://`; a `musculoplan bridge`
//! that trusts it (`--ca`) streams an execution end to end, and one that
//! does not (the system's roots, or another CA) is refused at the
//! handshake and never drives its sink.

mod bridge_common;

use std::net::SocketAddr;
use std::path::Path;
use std::time::Duration;

use bridge_common::{
    Bridge, ServeProcess, Server, UdpProbe, credentials_file, scratch, self_signed,
    write_self_signed,
};
use musculoplan::bridge::server::credentials::CredentialSet;
use musculoplan::bridge::server::hub::HubConfig;
use musculoplan_api::bridge::{FrameSource, Phase};
use serde_json::{Value, json};
use tokio::io::{AsyncReadExt, AsyncWriteExt};

const SECS: Duration = Duration::from_secs(15);
const OPERATOR: &str = "tls-operator-0123456789";
const RIG: &str = "tls-rig-token-0123456789";

/// One HTTPS request trusting `ca` alone: status and JSON body.
async fn https(
    addr: SocketAddr,
    ca: &Path,
    method: &str,
    path: &str,
    body: Option<Value>,
) -> (u16, Value) {
    let connector =
        tokio_rustls::TlsConnector::from(musculoplan::tls::client_config(Some(ca)).unwrap());
    let tcp = tokio::net::TcpStream::connect(addr).await.unwrap();
    let name = rustls::pki_types::ServerName::try_from("localhost").unwrap();
    let mut tls = connector.connect(name, tcp).await.unwrap();
    let body = body.map(|b| b.to_string()).unwrap_or_default();
    let request = format!(
        "{method} {path} HTTP/1.1\r\nHost: localhost\r\nAuthorization: Bearer {OPERATOR}\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    tls.write_all(request.as_bytes()).await.unwrap();
    let mut raw = Vec::new();
    // The server may close without close_notify once it has answered.
    let _ = tls.read_to_end(&mut raw).await;
    let text = String::from_utf8(raw).unwrap();
    let (head, body) = text.split_once("\r\n\r\n").expect("an HTTP response");
    let status = head.split_whitespace().nth(1).unwrap().parse().unwrap();
    (status, serde_json::from_str(body).unwrap_or(Value::Null))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_wss_bridge_trusting_the_ca_streams_and_one_that_does_not_is_refused() {
    let _serial = bridge_common::serial().await;
    let dir = scratch("tls");
    let (cert_pem, key_pem) = write_self_signed(&dir);
    let other = dir.join("other-ca.pem");
    std::fs::write(&other, self_signed("some other CA").0).unwrap();

    let server = Server::start_tls(
        "127.0.0.1:0".parse().unwrap(),
        HubConfig {
            credentials: Some(
                CredentialSet::parse(&credentials_file(&[
                    ("operator", "op", OPERATOR),
                    ("rig", "tls-arm", RIG),
                ]))
                .unwrap(),
            ),
            timeout: Duration::from_secs(2),
            ..HubConfig::default()
        },
        Some(musculoplan::tls::server_config(&cert_pem, &key_pem).unwrap()),
    )
    .await;
    let wss = format!("wss://localhost:{}", server.addr.port());
    let ca = cert_pem.to_str().unwrap();

    // Without the CA: the system's roots (made deterministic with
    // SSL_CERT_FILE), or another CA, refuse the server's certificate.
    let probe = UdpProbe::bind().await;
    for (extra, env) in [
        (vec![], vec![("SSL_CERT_FILE", other.to_str().unwrap())]),
        (vec!["--ca", other.to_str().unwrap()], vec![]),
    ] {
        let mut env = env;
        env.push(("MUSCULOPLAN_BRIDGE_TOKEN", RIG));
        let mut refused = Bridge::spawn_with_env(&wss, "tls-arm", &probe.url(), &extra, &env);
        let e = refused.event("connect_failed", SECS).await;
        let reason = e["reason"].as_str().unwrap();
        assert!(reason.contains("invalid peer certificate"), "{reason}");
        assert!(reason.contains("UnknownIssuer"), "{reason}");
        drop(refused);
    }
    // Plain ws:// to the TLS port is no WebSocket either.
    let mut plain = Bridge::spawn_with_token(
        &format!("ws://127.0.0.1:{}", server.addr.port()),
        "tls-arm",
        "stdout",
        &[],
        RIG,
    );
    plain.event("connect_failed", SECS).await;
    drop(plain);
    // Nothing reached the sink but the bridges' own safe set-points.
    while let Some((_, f)) = probe.recv(Duration::from_millis(200)).await {
        assert_ne!(f.source, FrameSource::Server, "{f:?}");
    }

    // With it: connected, an execution streamed over wss:// end to end,
    // started and followed over HTTPS.
    // A long watchdog: shared CI cores stall processes for tens of ms.
    let extra = ["--ca", ca, "--watchdog-ms", "1000"];
    let mut bridge = Bridge::spawn_with_token(&wss, "tls-arm", &probe.url(), &extra, RIG);
    bridge.event("connected", SECS).await;
    let tension = [40.0, 0.0, 25.0, 0.0, 10.0, 5.0];
    let (code, st) = https(
        server.addr,
        &cert_pem,
        "POST",
        "/v1/executions",
        Some(
            json!({"rig": "tls-arm", "tension": tension, "ramp": 0.2, "hold": 0.2, "rate_hz": 200}),
        ),
    )
    .await;
    assert_eq!(code, 201, "{st}");
    let id = st["id"].as_u64().unwrap();
    let frames = probe
        .until(SECS, |f| {
            f.source == FrameSource::Server && f.phase == Phase::Safe
        })
        .await;
    assert!(
        frames.iter().any(|(_, f)| f.phase == Phase::Hold
            && f.tension
                .iter()
                .zip(tension)
                .all(|(a, b)| (a - b).abs() < 1e-3)),
        "the hold reached the sink"
    );
    let done = loop {
        let (code, s) = https(
            server.addr,
            &cert_pem,
            "GET",
            &format!("/v1/executions/{id}"),
            None,
        )
        .await;
        assert_eq!(code, 200, "{s}");
        if s["state"] != "running" && s["state"] != "pending" {
            break s;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    assert_eq!(done["state"], "completed", "{done}");
    server.hub.journal().flush().await.unwrap();
    assert_eq!(
        server.hub.journal().frames_of(id).await.unwrap().len() as u64,
        done["frames_sent"].as_u64().unwrap()
    );
    bridge.terminate().await;
    server.stop().await;
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn plain_http_on_a_non_loopback_address_warns_and_tls_does_not() {
    let _serial = bridge_common::serial().await;
    let dir = scratch("tls-warn");
    let (cert_pem, key_pem) = write_self_signed(&dir);
    const WARNING: &str = "serving plain HTTP on a non-loopback address";
    let tls = [
        "--tls-cert",
        cert_pem.to_str().unwrap(),
        "--tls-key",
        key_pem.to_str().unwrap(),
    ];
    for (listen, tls, warns) in [
        ("0.0.0.0:0", &[][..], true),
        ("0.0.0.0:0", &tls[..], false),
        ("127.0.0.1:0", &[][..], false),
    ] {
        let mut args = vec!["--listen", listen];
        args.extend_from_slice(tls);
        let server = ServeProcess::spawn(&args, &[], "info");
        // Logged after the warning would be.
        server.wait_line("motor bridge disabled", 1, SECS).await;
        let log = server.log();
        assert_eq!(log.contains(WARNING), warns, "{listen} {tls:?}:\n{log}");
        if warns {
            assert!(log.contains("WARN"), "{log}");
        }
        assert!(log.contains(&format!("tls={}", !tls.is_empty())), "{log}");
    }
    // Half a TLS configuration is a usage error.
    let half = ServeProcess::spawn(&["--tls-cert", cert_pem.to_str().unwrap()], &[], "info");
    let mut child = half.child;
    let exit = tokio::time::timeout(SECS, child.wait())
        .await
        .unwrap()
        .unwrap();
    assert_eq!(exit.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}
