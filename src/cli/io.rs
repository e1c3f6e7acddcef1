//! The command's input and output: a request read from a file or standard
//! input, a response or the JSON error object (the same body as HTTP's,
//! exit 2) printed on standard output.

use std::io::Read;
use std::path::PathBuf;
use std::process::ExitCode;

use musculoplan::error::{Error, ErrorCode};
use musculoplan_api::decode::decode_object;
use musculoplan_api::finite::non_finite;

/// The request bytes of `file`, or of standard input. A file that cannot be
/// read is a failed request like any other: the JSON error object, exit 2.
pub fn read_input(file: Option<&PathBuf>) -> Result<Vec<u8>, Error> {
    let unreadable = |what: String, e: std::io::Error| {
        Error::field(
            ErrorCode::BadRequest,
            "file",
            format!("cannot read {what}: {e}"),
        )
    };
    match file {
        Some(path) => std::fs::read(path).map_err(|e| unreadable(path.display().to_string(), e)),
        None => {
            let mut buf = Vec::new();
            std::io::stdin()
                .read_to_end(&mut buf)
                .map_err(|e| unreadable("standard input".to_owned(), e))?;
            Ok(buf)
        }
    }
}

/// Writes `text` to standard output. A reader that stops early (`| head`)
/// closes the pipe: that is not an error of ours, so it ends quietly.
pub fn emit(text: &str) -> ExitCode {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("musculoplan: cannot write the output: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Prints `value` as JSON. An answer holding a NaN or an infinity (which
/// serde_json would print as `null`) is not printed: it is a fault, said on
/// standard error with the path of the number, exit 1.
pub fn print_json<T: serde::Serialize>(value: &T) -> ExitCode {
    if let Some(at) = non_finite(value) {
        eprintln!("musculoplan: the answer has a non-finite number at `{at}`");
        return ExitCode::FAILURE;
    }
    match serde_json::to_string_pretty(value) {
        Ok(s) => emit(&(s + "\n")),
        Err(e) => {
            eprintln!("musculoplan: cannot encode the output: {e}");
            ExitCode::FAILURE
        }
    }
}

/// A request error: the same body as HTTP's, on standard output, exit 2.
pub fn fail(err: &Error) -> ExitCode {
    print_json(&err.to_body());
    ExitCode::from(2)
}

/// Reads the request object in `file` (or standard input), answers it with
/// `respond` and prints the response, as the HTTP route would.
pub fn answer<Req, Resp>(
    file: Option<&PathBuf>,
    respond: impl FnOnce(&Req) -> Result<Resp, Error>,
) -> ExitCode
where
    Req: serde::de::DeserializeOwned,
    Resp: serde::Serialize,
{
    match read_input(file)
        .and_then(|bytes| decode_object::<Req>(&bytes).map_err(Error::from_detail))
    {
        Ok(request) => match respond(&request) {
            Ok(response) => print_json(&response),
            Err(e) => fail(&e),
        },
        Err(e) => fail(&e),
    }
}
