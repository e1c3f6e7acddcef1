-- wrk script: a mix of the service's POST and GET routes, and a per-status
-- tally printed as one JSON line ("STATUS_MIX {...}") when the run ends.
-- Bodies: valid plans (conventional and shaped, short simulation), an
-- unreachable goal (422), malformed JSON (400), a small potential grid and a
-- two-request batch; plus /healthz and /readyz.
local routes = {
  {"POST", "/v1/plan", '{"start":[0.2,0.4],"goal":[-0.2,0.2],"method":"conventional","simulate":{"duration":0.5,"dt":0.01}}'},
  {"POST", "/v1/plan", '{"start":[-0.2,0.3],"goal":[-0.094,0.406],"arrival_time":1.0,"simulate":{"duration":1.0,"dt":0.01}}'},
  {"POST", "/v1/plan", '{"start":[-0.2,0.3],"goal":[-0.306,0.194],"solver":"nelder_mead","simulate":false}'},
  {"POST", "/v1/plan", '{"start":[0.2,0.4],"goal":[0.9,0.0]}'},
  {"POST", "/v1/plan", '{"start":[0.2,0.4],"goal":'},
  {"POST", "/v1/potential", '{"start":[0.2,0.4],"goal":[-0.2,0.2],"method":"conventional","potential":{"x":[-0.45,0.45],"y":[0.0,0.55],"resolution":[31,21]}}'},
  {"POST", "/v1/batch", '{"requests":[{"start":[0.2,0.4],"goal":[-0.2,0.2],"simulate":false},{"start":[-0.2,0.3],"goal":[-0.2,0.45],"arrival_time":0.08,"simulate":false}]}'},
  {"GET", "/healthz", nil},
  {"GET", "/readyz", nil},
}

local threads = {}
function setup(thread)
  thread:set("id", #threads + 1)
  table.insert(threads, thread)
end

-- Globals (not locals): done() reads them from each thread with thread:get.
counts = {}
i = 0
reqs = {}
function init(args)
  for k, r in ipairs(routes) do
    local headers = {}
    if r[3] then headers["Content-Type"] = "application/json" end
    reqs[k] = wrk.format(r[1], r[2], headers, r[3])
  end
  i = id or 0
end

function request()
  i = i % #reqs + 1
  return reqs[i]
end

function response(status, headers, body)
  counts[status] = (counts[status] or 0) + 1
end

function done(summary, latency, requests)
  local total = {}
  for _, t in ipairs(threads) do
    local c = t:get("counts")
    for s, n in pairs(c) do total[s] = (total[s] or 0) + n end
  end
  local parts = {}
  for s, n in pairs(total) do table.insert(parts, string.format('"%d":%d', s, n)) end
  table.sort(parts)
  local e = summary.errors
  io.write(string.format(
    'STATUS_MIX {"requests":%d,"statuses":{%s},"errors":{"connect":%d,"read":%d,"write":%d,"status":%d,"timeout":%d},"p50_ms":%.1f,"p99_ms":%.1f}\n',
    summary.requests, table.concat(parts, ","), e.connect, e.read, e.write, e.status, e.timeout,
    latency:percentile(50) / 1000, latency:percentile(99) / 1000))
end
