//! A JSON body posted over HTTP. Included with
//! `#[path = "support/post.rs"] mod post;` next to `mod support;`.

use crate::support::{Server, client};

/// POST `body`, declared as JSON, to `path`.
pub async fn post_json(server: &Server, path: &str, body: &str) -> reqwest::Response {
    client()
        .post(server.url(path))
        .header("content-type", "application/json")
        .body(body.to_owned())
        .send()
        .await
        .unwrap()
}
