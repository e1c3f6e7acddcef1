//! The single-page planner at `/`: plain HTML, CSS and JavaScript from
//! `web/`, embedded in the binary. It talks only to this server (a
//! Content-Security-Policy of `'self'` makes the browser enforce that).

use axum::Router;
use axum::http::header;
use axum::response::IntoResponse;
use axum::routing::get;

const INDEX: &str = include_str!("../../web/index.html");
const SCRIPT: &str = include_str!("../../web/app.js");
const ARM_SCRIPT: &str = include_str!("../../web/arm.js");
const DOM_SCRIPT: &str = include_str!("../../web/dom.js");
const CALIBRATION_SCRIPT: &str = include_str!("../../web/calibration.js");
const STYLE: &str = include_str!("../../web/app.css");

/// Everything from this origin only; inline SVG figures need no more
/// (plotters writes presentation attributes, not style attributes).
pub const CONTENT_SECURITY_POLICY: &str = "default-src 'self'; img-src 'self' data: blob:; \
     style-src 'self'; script-src 'self'; connect-src 'self'; base-uri 'none'; \
     form-action 'self'; frame-ancestors 'none'";

/// `GET /`, its scripts (`/app.js`; `/arm.js`, the arm editor;
/// `/calibration.js`, the calibration panel; `/dom.js`, what the page's
/// scripts share) and `GET /app.css`.
pub fn routes<S: Clone + Send + Sync + 'static>() -> Router<S> {
    Router::new()
        .route("/", get(index))
        .route("/app.js", get(|| script(SCRIPT)))
        .route("/arm.js", get(|| script(ARM_SCRIPT)))
        .route("/dom.js", get(|| script(DOM_SCRIPT)))
        .route("/calibration.js", get(|| script(CALIBRATION_SCRIPT)))
        .route("/app.css", get(style))
}

async fn index() -> impl IntoResponse {
    (
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8"),
            (header::CONTENT_SECURITY_POLICY, CONTENT_SECURITY_POLICY),
            (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
        ],
        INDEX,
    )
}

async fn script(source: &'static str) -> impl IntoResponse {
    (
        [
            (header::CONTENT_TYPE, "text/javascript; charset=utf-8"),
            (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
        ],
        source,
    )
}

async fn style() -> impl IntoResponse {
    (
        [
            (header::CONTENT_TYPE, "text/css; charset=utf-8"),
            (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
        ],
        STYLE,
    )
}
