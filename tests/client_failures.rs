//! The typed client tells its failures apart: a refusal with the error
//! object (`Api`), no answer (`Transport`: nothing listening, or no answer
//! within the timeout) and an answer that is not the contract's (`Decode`:
//! a proxy's HTML error page, a body of another type). The servers here are
//! raw TCP stand-ins that answer one fixed response.

use std::time::Duration;

use musculoplan_api::PlanRequest;
use musculoplan_api::client::{Client, ClientError};
use reqwest::StatusCode;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpListener;

/// A server that answers every connection with `response` once the
/// request's head has arrived (`None`: reads, never answers).
async fn stand_in(response: Option<String>) -> String {
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let base = format!("http://{}", listener.local_addr().unwrap());
    tokio::spawn(async move {
        loop {
            let Ok((mut tcp, _)) = listener.accept().await else {
                return;
            };
            let response = response.clone();
            tokio::spawn(async move {
                let mut seen = Vec::new();
                let mut buf = [0u8; 4096];
                while !seen.windows(4).any(|w| w == b"\r\n\r\n") {
                    match tcp.read(&mut buf).await {
                        Ok(0) | Err(_) => return,
                        Ok(n) => seen.extend_from_slice(&buf[..n]),
                    }
                }
                match response {
                    Some(r) => {
                        let _ = tcp.write_all(r.as_bytes()).await;
                    }
                    // Hold the connection open, silent.
                    None => std::future::pending::<()>().await,
                }
            });
        }
    });
    base
}

/// An HTTP/1.1 response: status line, `headers` (each ending in CRLF), body.
fn http(status: &str, headers: &str, body: &str) -> String {
    format!(
        "HTTP/1.1 {status}\r\n{headers}content-length: {}\r\nconnection: close\r\n\r\n{body}",
        body.len()
    )
}

fn client(base: &str) -> Client {
    let http = reqwest::Client::builder().no_proxy().build().unwrap();
    Client::builder(base)
        .http_client(http)
        .timeout(Duration::from_millis(300))
        .build()
        .unwrap()
}

fn fig4() -> PlanRequest {
    PlanRequest::new([0.2, 0.4], [-0.2, 0.2])
}

#[tokio::test]
async fn a_refusal_carries_the_error_object_and_retry_after() {
    let body = r#"{"error":{"code":"overloaded","message":"busy"}}"#;
    let headers = "content-type: application/json\r\nretry-after: 7\r\n";
    let base = stand_in(Some(http("503 Service Unavailable", headers, body))).await;
    let e = client(&base).plan(&fig4()).await.unwrap_err();
    let ClientError::Api {
        status,
        body,
        retry_after,
    } = &e
    else {
        panic!("{e:?}");
    };
    assert_eq!(*status, StatusCode::SERVICE_UNAVAILABLE);
    assert_eq!(
        (body.error.code.as_str(), body.error.field.as_deref()),
        ("overloaded", None)
    );
    assert_eq!(*retry_after, Some(Duration::from_secs(7)));
    assert_eq!(
        e.to_string(),
        "HTTP 503 Service Unavailable: busy (overloaded)"
    );
}

#[tokio::test]
async fn nothing_listening_or_no_answer_in_time_is_a_transport_error() {
    let closed = {
        let l = TcpListener::bind("127.0.0.1:0").await.unwrap();
        format!("http://{}", l.local_addr().unwrap())
    };
    let e = client(&closed).defaults().await.unwrap_err();
    assert!(
        matches!(e, ClientError::Transport(ref t) if t.is_connect()),
        "{e:?}"
    );
    assert_eq!((e.status(), e.detail()), (None, None));

    let silent = stand_in(None).await;
    let e = client(&silent).scenarios().await.unwrap_err();
    assert!(
        matches!(e, ClientError::Transport(ref t) if t.is_timeout()),
        "{e:?}"
    );
}

#[tokio::test]
async fn an_answer_outside_the_contract_is_a_decode_error_with_its_status() {
    let proxy = stand_in(Some(http(
        "502 Bad Gateway",
        "content-type: text/html\r\n",
        "<html><body>upstream down</body></html>",
    )))
    .await;
    let e = client(&proxy).plan(&fig4()).await.unwrap_err();
    assert!(
        matches!(e, ClientError::Decode { status, .. } if status == StatusCode::BAD_GATEWAY),
        "{e:?}"
    );
    assert_eq!(e.code(), None);

    let other = stand_in(Some(http(
        "200 OK",
        "content-type: application/json\r\n",
        r#"{"status":"ok"}"#,
    )))
    .await;
    let e = client(&other).plan(&fig4()).await.unwrap_err();
    assert!(
        matches!(e, ClientError::Decode { status, .. } if status == StatusCode::OK),
        "{e:?}"
    );
    assert!(e.to_string().contains("missing field"), "{e}");
}
