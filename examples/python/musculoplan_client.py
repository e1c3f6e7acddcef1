"""What the three examples share: the base URL, JSON calls that fail loudly.

Each example runs as a plain script (``python plan_fig4.py``); Python puts the
script's own directory on ``sys.path``, so ``import musculoplan_client``
finds this file with no install step.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from typing import Any, Callable

import requests

DEFAULT_URL = "http://127.0.0.1:8080"

# Plans are computed in a bounded pool on the server (30 s compute limit by
# default); the read timeout leaves room for the queue in front of it.
TIMEOUT = (5, 120)


class ApiError(Exception):
    """A request the server refused or could not answer."""


def parser(description: str) -> argparse.ArgumentParser:
    """An argument parser with the shared ``--url`` option."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument(
        "--url",
        default=os.environ.get("MUSCULOPLAN_URL", DEFAULT_URL),
        help="base URL of the musculoplan server "
        "(default: $MUSCULOPLAN_URL, else %(default)s)",
    )
    return p


class Client:
    """A musculoplan server at ``base_url``, spoken to in JSON."""

    def __init__(self, base_url: str) -> None:
        self.base_url = base_url.rstrip("/")
        self.session = requests.Session()

    def get(self, path: str) -> Any:
        return self._call("GET", path, None)

    def post(self, path: str, body: Any) -> Any:
        return self._call("POST", path, body)

    def _call(self, method: str, path: str, body: Any) -> Any:
        url = self.base_url + path
        try:
            r = self.session.request(method, url, json=body, timeout=TIMEOUT)
        except requests.RequestException as e:
            raise ApiError(f"{method} {url}: {e}") from e
        if not r.ok:
            raise ApiError(f"{method} {url}: HTTP {r.status_code}\n{describe_error(r)}")
        try:
            return r.json()
        except ValueError as e:
            raise ApiError(f"{method} {url}: the answer is not JSON: {r.text[:300]!r}") from e


def describe_error(r: requests.Response) -> str:
    """The server's error object ``{"error": {"code", "field", "message"}}``,
    readable, with the body itself beneath it; any other body as it came."""
    try:
        err = r.json()["error"]
        head = f"{err['code']}"
        if err.get("field"):
            head += f" (field {err['field']})"
        return f"{head}: {err['message']}\n{r.text}"
    except (ValueError, KeyError, TypeError):
        return r.text[:1000] or "(empty body)"


def for_method(request: dict, method: str) -> dict:
    """``request`` planned with ``method``: the server refuses a field the
    method does not read, so the ones only another method reads are dropped
    (as the server's own comparisons do)."""
    out = dict(request, method=method)
    if method != "conventional":
        out.pop("k_e", None)
    if method == "conventional":
        out.pop("max_sensitivity", None)
    if method != "tracking":
        out.pop("command_dt", None)
        out.pop("terminal", None)
    return out


def finite(x: Any) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def run(main: Callable[[argparse.Namespace], None], args: argparse.Namespace) -> None:
    """Runs ``main``; a failed call prints the server's answer and exits 1."""
    try:
        main(args)
    except ApiError as e:
        print(f"musculoplan: {e}", file=sys.stderr)
        sys.exit(1)
