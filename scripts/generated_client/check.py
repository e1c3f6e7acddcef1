"""Drives a musculoplan server through a client generated from openapi.yaml
by openapi-python-client, and checks what it parses against the server's
raw JSON:

    python check.py PACKAGE_DIR BASE_URL

PACKAGE_DIR holds the generated package `musculoplan_client`. Checks:
Fig. 4 plans and every number the typed response holds equals the raw
answer's; the presets parse (the default arm, every scenario by name); a
refused plan is a typed 422 error object naming the field; and every bridge
message of the document's two tagged unions parses into its generated
model class, chosen by the discriminator's mapping, and serialises back to
the same JSON.
"""

import importlib
import json
import sys
import urllib.request

package_dir, base_url = sys.argv[1], sys.argv[2]
sys.path.insert(0, package_dir)

from musculoplan_client import Client  # noqa: E402
from musculoplan_client.api.planning import plan  # noqa: E402
from musculoplan_client.api.presets import defaults, get, list_ as list_scenarios  # noqa: E402
from musculoplan_client.models import ErrorBody, PlanRequest, PlanResponse  # noqa: E402


def check(ok, what):
    if not ok:
        sys.exit(f"FAIL: {what}")


def raw(method, path, body=None):
    """The server's own bytes for a request, as JSON (status, value)."""
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base_url + path, data=data, method=method)
    if data is not None:
        req.add_header("content-type", "application/json")
    try:
        with urllib.request.urlopen(req) as r:
            return r.status, json.load(r)
    except urllib.error.HTTPError as e:
        return e.code, json.load(e)


def same(typed, wire, path="$"):
    """`typed` (a generated model's to_dict()) equals the raw JSON `wire`."""
    if isinstance(wire, dict):
        check(isinstance(typed, dict), f"{path}: {typed!r} is not an object")
        check(set(typed) == set(wire), f"{path}: keys {sorted(typed)} != {sorted(wire)}")
        for k in wire:
            same(typed[k], wire[k], f"{path}.{k}")
    elif isinstance(wire, list):
        check(isinstance(typed, list) and len(typed) == len(wire), f"{path}: length differs")
        for i, (t, w) in enumerate(zip(typed, wire)):
            same(t, w, f"{path}[{i}]")
    else:
        check(typed == wire, f"{path}: {typed!r} != {wire!r}")


client = Client(base_url=base_url, raise_on_unexpected_status=True)

# ------------------------------------------------------------ presets
response = get.sync_detailed(client=client, name="fig4")
check(response.status_code == 200, f"GET /v1/scenarios/fig4: {response.status_code}")
fig4 = response.parsed
check(isinstance(fig4, PlanRequest), f"fig4 parsed as {type(fig4).__name__}")
_, fig4_wire = raw("GET", "/v1/scenarios/fig4")
same(fig4.to_dict(), fig4_wire, "fig4")

arm = defaults.sync(client=client)
_, arm_wire = raw("GET", "/v1/defaults")
check(len(arm.muscles) == 6, f"{len(arm.muscles)} muscles")
same(arm.to_dict(), arm_wire, "defaults")

scenarios = list_scenarios.sync(client=client)
names = sorted(scenarios.additional_properties)
check("fig4" in names and "table3-a" in names, f"scenarios {names}")
for name in names:
    check(isinstance(scenarios[name], PlanRequest), f"{name} is not a PlanRequest")
print(f"  presets: default arm, {len(names)} scenarios ({', '.join(names)})")

# -------------------------------------------------------------- plan
body = fig4.to_dict()
body["simulate"] = {"duration": 2.0, "dt": 0.01}
request = PlanRequest.from_dict(body)
response = plan.sync_detailed(client=client, body=request)
check(response.status_code == 200, f"POST /v1/plan: {response.status_code}")
planned = response.parsed
check(isinstance(planned, PlanResponse), f"plan parsed as {type(planned).__name__}")
status, wire = raw("POST", "/v1/plan", body)
check(status == 200, f"raw plan: {status}")
typed = planned.to_dict()
# The solver's wall time differs between two runs; nothing else may.
typed["optimizer"].pop("solve_seconds")
wire["optimizer"].pop("solve_seconds")
same(typed, wire, "plan")
check(planned.tension == wire["tension"], "tension")
check(planned.stability.stable is True, "Fig. 4's goal is stable")
final_error = planned.metrics.final_error
print(f"  plan: tension {[round(v, 3) for v in planned.tension]} N, "
      f"final error {final_error * 1e3:.3f} mm, {len(planned.simulation.t)} samples")

# --------------------------------------------------- a typed 422 error
bad = dict(body, goal=[0.9, 0.0])
response = plan.sync_detailed(client=client, body=PlanRequest.from_dict(bad))
check(response.status_code == 422, f"unreachable goal: {response.status_code}")
error = response.parsed
check(isinstance(error, ErrorBody), f"422 parsed as {type(error).__name__}")
check((error.error.code, error.error.field) == ("unreachable", "goal"),
      f"error {error.error.code} at {error.error.field}")
_, wire = raw("POST", "/v1/plan", bad)
same(error.to_dict(), wire, "error")
print(f"  422: {error.error.code} at {error.error.field}: {error.error.message}")

# ------------------------------------------ the bridge's tagged unions
_, document = raw("GET", "/openapi.json")
schemas = document["components"]["schemas"]
limits = {"v_min": [0.0] * 6, "v_max": [500.0] * 6, "slew": 2000.0, "safe": [0.0] * 6}
examples = {
    "ClientMessage": [
        {"type": "hello", "protocol": 1, "limits": limits, "setpoint": [0.0] * 6,
         "watchdog_ms": 200, "sink": "udp", "agent": "musculoplan-bridge 0.1.0"},
        {"type": "heartbeat", "last_seq": 9, "setpoint": [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
         "state": "streaming", "applied": 9, "dropped": 0, "sink_errors": 0},
    ],
    "ServerMessage": [
        {"type": "welcome", "protocol": 1, "rig": "lab-arm-1", "session": 3,
         "heartbeat_ms": 250, "timeout_ms": 1500, "limits": limits},
        {"type": "frame", "seq": 17, "t": 0.034, "tension": [0.0, 12.5, 3.1, 0.0, 7.2, 4.4],
         "phase": "ramp"},
        {"type": "heartbeat", "time": 1.5, "last_seq": 17},
        {"type": "execution", "id": 4, "state": "aborted", "reason": "e-stop"},
        {"type": "estop", "reason": "POST /v1/bridge/estop"},
    ],
}
models = importlib.import_module("musculoplan_client.models")
for union, messages in examples.items():
    schema = schemas[union]
    check("discriminator" in schema and "allOf" not in json.dumps(schema["oneOf"]),
          f"{union} is not a oneOf of references with a discriminator")
    discriminator = schema["discriminator"]
    prop, mapping = discriminator["propertyName"], discriminator["mapping"]
    check({m[prop] for m in messages} == set(mapping),
          f"{union}: examples cover {sorted(m[prop] for m in messages)}, mapping {sorted(mapping)}")
    for message in messages:
        name = mapping[message[prop]].rsplit("/", 1)[1]
        cls = getattr(models, name)
        parsed = cls.from_dict(message)
        check(parsed.type_.value == message[prop], f"{name}: type {parsed.type_}")
        same(parsed.to_dict(), message, name)
    print(f"  {union}: {', '.join(sorted(mapping))} parsed by their model classes")

frame = models.ServerMessageFrame.from_dict(examples["ServerMessage"][1])
check((frame.seq, frame.phase, frame.tension[1]) == (17, models.Phase.RAMP, 12.5),
      f"frame fields {frame.seq}, {frame.phase}, {frame.tension}")
