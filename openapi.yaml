openapi: 3.1.0
info:
  title: musculoplan
  description: 'Sensor-less trajectory shaping for musculoskeletal arms by muscular internal force feedforward (Matsutani, Tahara, Kino). Units are SI (m, rad, s, N, N m). Every error is the JSON object `{"error": {"code", "field", "message"}}`.'
  license:
    name: MIT OR Apache-2.0
    identifier: MIT OR Apache-2.0
  version: 0.1.0
paths:
  /healthz:
    get:
      tags:
      - operations
      summary: 'Liveness: 200 while the process serves HTTP.'
      operationId: healthz
      responses:
        '200':
          description: Alive
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Health'
              example:
                status: ok
                version: 0.1.0
  /metrics:
    get:
      tags:
      - operations
      summary: |-
        Prometheus metrics: request counts and latencies per route, pool
        occupancy, rejections (503) and timeouts (504).
      operationId: metrics
      responses:
        '200':
          description: Prometheus text exposition format 0.0.4
          content:
            text/plain; version=0.0.4:
              schema:
                type: string
              example: |
                # TYPE http_requests_total counter
                http_requests_total{method="POST",route="/v1/plan",status="200"} 3
  /openapi.json:
    get:
      tags:
      - operations
      summary: This OpenAPI 3.1 document (also what `/docs` renders).
      operationId: openapi_json
      responses:
        '200':
          description: OpenAPI 3.1 document
          content:
            application/json:
              schema:
                type: object
  /readyz:
    get:
      tags:
      - operations
      summary: |-
        Readiness: 200 when a small plan would be admitted now; 503 when the
        small lane's workers and queue are full (`saturated`) or the server is
        shutting down (`draining`), so that a load balancer routes elsewhere. A
        full study lane alone leaves the server ready: the small lane still
        answers at once, and a study is refused with its own 503.
      operationId: readyz
      responses:
        '200':
          description: Ready
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Readiness'
              example:
                lanes:
                  small:
                    busy: 0
                    queue: 64
                    queued: 0
                    workers: 3
                  study:
                    busy: 3
                    queue: 64
                    queued: 0
                    workers: 3
                status: ready
        '503':
          description: Saturated or draining
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Readiness'
              example:
                lanes:
                  small:
                    busy: 1
                    queue: 64
                    queued: 0
                    workers: 3
                  study:
                    busy: 0
                    queue: 64
                    queued: 0
                    workers: 3
                status: draining
  /v1/batch:
    post:
      tags:
      - planning
      summary: |-
        Plan every request of the list (in parallel) and answer them in order.
        A request that fails yields its error object in its slot; the batch as
        a whole fails only when it is malformed, too long, or the server is busy.
      operationId: batch
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/BatchRequest'
            example:
              requests:
              - goal:
                - -0.2
                - 0.2
                method: conventional
                simulate: false
                start:
                - 0.2
                - 0.4
              - arrival_time: 1.0
                goal:
                - -0.094
                - 0.406
                simulate: false
                start:
                - -0.2
                - 0.3
              - goal:
                - 0.9
                - 0.0
                simulate: false
                start:
                - -0.2
                - 0.3
        required: true
      responses:
        '200':
          description: One result per request, in order
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/BatchResponse'
        '400':
          description: Malformed JSON
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: invalid_json
                  message: trailing characters at line 1 column 44
        '408':
          description: The body did not arrive in time (a client that stalls half-way)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: request_timeout
                  message: the request was not completed in time
        '413':
          description: Body larger than the server's limit (`--body-limit`)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: payload_too_large
                  message: request body exceeds the limit of 1048576 bytes
        '415':
          description: Missing or non-JSON Content-Type, or a Content-Encoding other than gzip
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                unsupported_media_type:
                  value:
                    error:
                      code: unsupported_media_type
                      message: 'expected a body with Content-Type: application/json'
                unsupported_media_type_Content-Encoding:
                  value:
                    error:
                      code: unsupported_media_type
                      field: Content-Encoding
                      message: Content-Encoding "br" is not supported; send the body uncompressed or as gzip
        '422':
          description: 'Well-formed but invalid or infeasible: `field` names the culprit'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                infeasible:
                  value:
                    error:
                      code: infeasible
                      field: v_max
                      message: 'stiffness infeasible: no tension within the bounds (lower = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0] N, upper = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0] N) makes the goal that stiff (λ_min(H(v)) ≥ 0.5 N·m/rad); raise v_max, or lower min_stiffness (null: no floor, the paper''s problem)'
                invalid_request:
                  value:
                    error:
                      code: invalid_request
                      field: sample
                      message: unknown field `sample`, expected one of `arm`, `plant`, `robustness`, `start`, `goal`, `method`, `path`, `command_dt`, `terminal`, `arrival_time`, `samples`, `v_max`, `v_min`, `solver`, `min_stiffness`, `max_sensitivity`, `k_e`, `simulate`, `potential` at line 1 column 51
                not_finite:
                  value:
                    error:
                      code: not_finite
                      field: goal[0]
                      message: must be a finite number (number out of range at line 1 column 36)
                out_of_range:
                  value:
                    error:
                      code: out_of_range
                      field: arrival_time
                      message: must be in [0.001, 60] s, got 0
                unreachable:
                  value:
                    error:
                      code: unreachable
                      field: goal
                      message: point [0.9, 0] is at distance 0.9000 m from the shoulder; reachable (non-singular) distances are 0.0820..0.5480 m
        '500':
          description: Server fault (details are in the server log, never in the response)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: internal
                  message: internal server error
        '501':
          description: A requested feature is not available in this build
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: not_implemented
                  field: solver
                  message: this solver is not available
        '503':
          description: 'Compute pool and queue full: retry after `Retry-After` seconds'
          headers:
            Retry-After:
              schema:
                type: integer
              description: Seconds to wait before retrying
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: overloaded
                  message: all 2 workers are busy and the queue of 64 is full; retry later
        '504':
          description: The computation exceeded the server's limit (`--timeout-ms`)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: timeout
                  message: the computation did not finish within 30000 ms
  /v1/bridge:
    get:
      tags:
      - bridge
      summary: The controller PC's WebSocket (one per rig).
      description: |-
        Upgrade with `Authorization: Bearer TOKEN`, the rig's own credential
        (an operator's, or another rig's, is 403). Protocol (JSON text messages
        tagged by `type`, `musculoplan_api::bridge`): the client sends `hello`
        (protocol 1, its limits `{v_min[6], v_max[6], slew, safe[6]}`, current
        set-point, watchdog), the server answers `welcome` (session, heartbeat
        interval, timeout, effective limits); then both send `heartbeat` every
        `heartbeat_ms`. While an execution runs the server streams frames
        `{"type":"frame","seq":N,"t":s,"tension":[6 × N],"phase":"ramp"|"hold"|"release"|"safe"}`
        at its `rate_hz`, `seq` +1 per frame within the session, every tension
        within the rig's limits and slew-limited; `execution` messages announce
        starts and ends, `estop` means "safe set-point now". A client silent for
        `timeout_ms` is disconnected and its execution aborted.
      operationId: bridge_socket
      parameters:
      - name: rig
        in: query
        description: 'Rig id: 1–64 of A–Z a–z 0–9 . _ -'
        required: true
        schema:
          type: string
      responses:
        '101':
          description: WebSocket upgrade
        '400':
          description: Missing or invalid rig id
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: invalid_rig
                  field: rig
                  message: '"lab arm" is not 1–64 of A–Z a–z 0–9 . _ -'
        '401':
          description: Missing or wrong bearer token
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: unauthorized
                  message: invalid bridge token
        '403':
          description: Not this rig's credential (another rig's, or an operator's)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: forbidden
                  field: rig
                  message: credential "lab-arm-2" may open rig "lab-arm-2" only, not "lab-arm-1"
        '409':
          description: The rig already has a controller connected
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: rig_connected
                  field: rig
                  message: rig "lab-arm-1" is already connected (one controller per rig)
        '426':
          description: Not a WebSocket upgrade
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: upgrade_required
                  message: 'not a WebSocket upgrade: Connection header did not include ''upgrade'''
        '429':
          description: The credential already holds its most rig sessions
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: too_many_sessions
                  message: credential "shared-token" already holds 8 rig sessions, its limit
        '503':
          description: 'Bridge disabled: no token configured on the server; Every rig slot of the server is taken'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                bridge_disabled:
                  value:
                    error:
                      code: bridge_disabled
                      message: 'the motor bridge is disabled: no bridge token is configured on the server'
                too_many_rigs:
                  value:
                    error:
                      code: too_many_rigs
                      field: rig
                      message: 'the bridge already serves 32 rigs, its limit: disconnect one first'
      security:
      - bridge_token: []
  /v1/bridge/estop:
    post:
      tags:
      - bridge
      summary: |-
        Emergency stop: every connected rig drops to its safe set-point at once
        (no ramp), every running execution is aborted, and the latch refuses new
        executions until `POST /v1/bridge/estop/reset`. Any valid credential
        may press it, a rig's included.
      operationId: estop
      responses:
        '200':
          description: E-stop sent
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/EstopResponse'
        '401':
          description: Missing or wrong bearer token
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: unauthorized
                  message: invalid bridge token
        '503':
          description: 'Bridge disabled: no token configured on the server'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: bridge_disabled
                  message: 'the motor bridge is disabled: no bridge token is configured on the server'
      security:
      - bridge_token: []
  /v1/bridge/estop/reset:
    post:
      tags:
      - bridge
      summary: |-
        Releases the e-stop latch (rigs stay at their safe set-points;
        operator credential).
      operationId: estop_reset
      responses:
        '200':
          description: Latch released
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/BridgeStatus'
        '401':
          description: Missing or wrong bearer token
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: unauthorized
                  message: invalid bridge token
        '403':
          description: 'A rig credential: this route needs an operator credential'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: forbidden
                  message: 'credential "lab-arm-1" is a rig credential: this route needs an operator credential'
        '503':
          description: 'Bridge disabled: no token configured on the server'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: bridge_disabled
                  message: 'the motor bridge is disabled: no bridge token is configured on the server'
      security:
      - bridge_token: []
  /v1/bridge/status:
    get:
      tags:
      - bridge
      summary: |-
        Connected rigs (limits, set-point, link state, telemetry) and the
        e-stop latch (operator credential).
      operationId: bridge_status
      responses:
        '200':
          description: Bridge state
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/BridgeStatus'
        '401':
          description: Missing or wrong bearer token
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: unauthorized
                  message: invalid bridge token
        '403':
          description: 'A rig credential: this route needs an operator credential'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: forbidden
                  message: 'credential "lab-arm-1" is a rig credential: this route needs an operator credential'
        '503':
          description: 'Bridge disabled: no token configured on the server'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: bridge_disabled
                  message: 'the motor bridge is disabled: no bridge token is configured on the server'
      security:
      - bridge_token: []
  /v1/calibrate:
    post:
      tags:
      - calibration
      summary: |-
        Fit the 24 attachment coordinates of `arm` so that every measured pose
        is a rest pose of its tension (the torque balance of Eq. 12, whitened by
        the measurement noise, with the prior `N(arm, prior_sigma²)`); the links
        stay as given. Poses that are no stable rest pose of the fitted model
        are left out and listed in `rejected`; poses whose residual the noise
        cannot explain are found by a robust fit, left out and listed in
        `outliers`. The answer's `arm` is ready to send as a plan's `arm` when
        `status` is `converged`.
      operationId: calibrate
      requestBody:
        description: '10 to 1,000 rest poses, each a tension and the measured joints or end point, and the noise of each kind given. The example: the ten tensions `POST /v1/calibrate/experiment` chooses for `{"count": 10, "v_min": 10, "v_max": 300, "seed": 1}` at their rest poses on the default arm, rounded.'
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/CalibrateRequest'
            example:
              measurements:
              - joints:
                - 1.3756
                - 1.2389
                tension:
                - 139.6
                - 215.0
                - 107.6
                - 199.9
                - 67.7
                - 42.0
              - joints:
                - 1.9982
                - 1.6141
                tension:
                - 190.0
                - 98.5
                - 180.4
                - 137.3
                - 19.7
                - 45.7
              - joints:
                - 1.6215
                - 1.9825
                tension:
                - 48.6
                - 177.3
                - 107.6
                - 268.3
                - 76.0
                - 18.1
              - joints:
                - 1.4336
                - 1.5631
                tension:
                - 47.1
                - 23.9
                - 84.9
                - 42.8
                - 170.6
                - 191.9
              - joints:
                - 0.8623
                - 2.3496
                tension:
                - 16.5
                - 48.1
                - 152.8
                - 177.1
                - 16.9
                - 12.2
              - joints:
                - 1.875
                - 0.7073
                tension:
                - 266.9
                - 11.7
                - 143.7
                - 296.3
                - 128.8
                - 219.3
              - joints:
                - 1.2181
                - 2.566
                tension:
                - 14.8
                - 243.5
                - 286.6
                - 231.7
                - 111.6
                - 21.8
              - joints:
                - 1.7554
                - 0.9317
                tension:
                - 155.3
                - 46.9
                - 226.8
                - 174.2
                - 11.9
                - 55.5
              - joints:
                - 1.8357
                - 0.7154
                tension:
                - 117.2
                - 107.7
                - 107.4
                - 136.3
                - 26.1
                - 24.5
              - joints:
                - 0.8033
                - 1.1737
                tension:
                - 47.0
                - 215.1
                - 189.0
                - 276.1
                - 82.6
                - 62.7
              noise:
                joints: 0.0017
              prior_sigma: 0.002
        required: true
      responses:
        '200':
          description: The fitted arm, its posterior σ, observability and residuals
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/CalibrateResponse'
        '400':
          description: Malformed JSON
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: invalid_json
                  message: trailing characters at line 1 column 44
        '408':
          description: The body did not arrive in time (a client that stalls half-way)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: request_timeout
                  message: the request was not completed in time
        '413':
          description: Body larger than the server's limit (`--body-limit`)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: payload_too_large
                  message: request body exceeds the limit of 1048576 bytes
        '415':
          description: Missing or non-JSON Content-Type, or a Content-Encoding other than gzip
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                unsupported_media_type:
                  value:
                    error:
                      code: unsupported_media_type
                      message: 'expected a body with Content-Type: application/json'
                unsupported_media_type_Content-Encoding:
                  value:
                    error:
                      code: unsupported_media_type
                      field: Content-Encoding
                      message: Content-Encoding "br" is not supported; send the body uncompressed or as gzip
        '422':
          description: 'Well-formed but invalid or infeasible: `field` names the culprit'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                infeasible:
                  value:
                    error:
                      code: infeasible
                      field: v_max
                      message: 'stiffness infeasible: no tension within the bounds (lower = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0] N, upper = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0] N) makes the goal that stiff (λ_min(H(v)) ≥ 0.5 N·m/rad); raise v_max, or lower min_stiffness (null: no floor, the paper''s problem)'
                invalid_request:
                  value:
                    error:
                      code: invalid_request
                      field: sample
                      message: unknown field `sample`, expected one of `arm`, `plant`, `robustness`, `start`, `goal`, `method`, `path`, `command_dt`, `terminal`, `arrival_time`, `samples`, `v_max`, `v_min`, `solver`, `min_stiffness`, `max_sensitivity`, `k_e`, `simulate`, `potential` at line 1 column 51
                not_finite:
                  value:
                    error:
                      code: not_finite
                      field: goal[0]
                      message: must be a finite number (number out of range at line 1 column 36)
                out_of_range:
                  value:
                    error:
                      code: out_of_range
                      field: arrival_time
                      message: must be in [0.001, 60] s, got 0
                unreachable:
                  value:
                    error:
                      code: unreachable
                      field: goal
                      message: point [0.9, 0] is at distance 0.9000 m from the shoulder; reachable (non-singular) distances are 0.0820..0.5480 m
        '500':
          description: Server fault (details are in the server log, never in the response)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: internal
                  message: internal server error
        '501':
          description: A requested feature is not available in this build
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: not_implemented
                  field: solver
                  message: this solver is not available
        '503':
          description: 'Compute pool and queue full: retry after `Retry-After` seconds'
          headers:
            Retry-After:
              schema:
                type: integer
              description: Seconds to wait before retrying
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: overloaded
                  message: all 2 workers are busy and the queue of 64 is full; retry later
        '504':
          description: The computation exceeded the server's limit (`--timeout-ms`)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: timeout
                  message: the computation did not finish within 30000 ms
  /v1/calibrate/experiment:
    post:
      tags:
      - calibration
      summary: |-
        Choose `count` tensions whose rest poses on `arm` (reachable in
        `region`, stable, within the bounds) determine the arrangement best: a
        greedy D-optimal choice among `candidates` seeded random ones (the same
        seed gives the same design). Apply each, let the arm come to rest,
        measure the pose and send the pairs to `POST /v1/calibrate`.
      operationId: experiment
      requestBody:
        description: How many tensions, their bounds; optionally the region, seed, candidates and the noise the poses will be measured with.
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/ExperimentRequest'
            example:
              count: 24
              seed: 1
              v_max: 300.0
              v_min: 10.0
        required: true
      responses:
        '200':
          description: The tensions, most informative first, with their predicted rest poses
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ExperimentResponse'
        '400':
          description: Malformed JSON
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: invalid_json
                  message: trailing characters at line 1 column 44
        '408':
          description: The body did not arrive in time (a client that stalls half-way)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: request_timeout
                  message: the request was not completed in time
        '413':
          description: Body larger than the server's limit (`--body-limit`)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: payload_too_large
                  message: request body exceeds the limit of 1048576 bytes
        '415':
          description: Missing or non-JSON Content-Type, or a Content-Encoding other than gzip
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                unsupported_media_type:
                  value:
                    error:
                      code: unsupported_media_type
                      message: 'expected a body with Content-Type: application/json'
                unsupported_media_type_Content-Encoding:
                  value:
                    error:
                      code: unsupported_media_type
                      field: Content-Encoding
                      message: Content-Encoding "br" is not supported; send the body uncompressed or as gzip
        '422':
          description: 'Well-formed but invalid or infeasible: `field` names the culprit'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                infeasible:
                  value:
                    error:
                      code: infeasible
                      field: v_max
                      message: 'stiffness infeasible: no tension within the bounds (lower = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0] N, upper = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0] N) makes the goal that stiff (λ_min(H(v)) ≥ 0.5 N·m/rad); raise v_max, or lower min_stiffness (null: no floor, the paper''s problem)'
                invalid_request:
                  value:
                    error:
                      code: invalid_request
                      field: sample
                      message: unknown field `sample`, expected one of `arm`, `plant`, `robustness`, `start`, `goal`, `method`, `path`, `command_dt`, `terminal`, `arrival_time`, `samples`, `v_max`, `v_min`, `solver`, `min_stiffness`, `max_sensitivity`, `k_e`, `simulate`, `potential` at line 1 column 51
                not_finite:
                  value:
                    error:
                      code: not_finite
                      field: goal[0]
                      message: must be a finite number (number out of range at line 1 column 36)
                out_of_range:
                  value:
                    error:
                      code: out_of_range
                      field: arrival_time
                      message: must be in [0.001, 60] s, got 0
                unreachable:
                  value:
                    error:
                      code: unreachable
                      field: goal
                      message: point [0.9, 0] is at distance 0.9000 m from the shoulder; reachable (non-singular) distances are 0.0820..0.5480 m
        '500':
          description: Server fault (details are in the server log, never in the response)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: internal
                  message: internal server error
        '501':
          description: A requested feature is not available in this build
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: not_implemented
                  field: solver
                  message: this solver is not available
        '503':
          description: 'Compute pool and queue full: retry after `Retry-After` seconds'
          headers:
            Retry-After:
              schema:
                type: integer
              description: Seconds to wait before retrying
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: overloaded
                  message: all 2 workers are busy and the queue of 64 is full; retry later
        '504':
          description: The computation exceeded the server's limit (`--timeout-ms`)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: timeout
                  message: the computation did not finish within 30000 ms
  /v1/calibrations:
    get:
      tags:
      - bridge
      summary: |-
        Calibration runs, newest first, from the journal (`?rig=ID`,
        `?limit=N` ≤ 1000).
      operationId: list_calibrations
      parameters:
      - name: rig
        in: query
        description: Only this rig
        required: false
        schema:
          type: string
      - name: limit
        in: query
        description: At most this many (default 100, max 1000)
        required: false
        schema:
          type: integer
          minimum: 0
      responses:
        '200':
          description: Calibration runs
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/CalibrationList'
        '401':
          description: Missing or wrong bearer token
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: unauthorized
                  message: invalid bridge token
        '403':
          description: 'A rig credential: this route needs an operator credential'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: forbidden
                  message: 'credential "lab-arm-1" is a rig credential: this route needs an operator credential'
        '422':
          description: Invalid query
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: out_of_range
                  field: limit
                  message: limit must be 1..1000
        '503':
          description: 'Bridge disabled: no token configured on the server'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: bridge_disabled
                  message: 'the motor bridge is disabled: no bridge token is configured on the server'
      security:
      - bridge_token: []
    post:
      tags:
      - bridge
      summary: |-
        Run a calibration on a rig: for each tension (given, or designed from
        `experiment` on the request's `arm`), ramp to it, hold it until the
        rig's reported joint speed stays below `rest_speed` (or `settle`
        elapses), average `samples_per_pose` readings of its pose, release it;
        then fit the poses at rest as `POST /v1/calibrate` does. Every pose is
        an execution (journalled, limits and e-stop as ever); the rig takes no
        other execution until the run ends. Poll `GET /v1/calibrations/{id}`
        for its progress and, once `completed`, the fitted `arm`.
      operationId: create_calibration
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/CalibrationRunRequest'
        required: true
      responses:
        '201':
          description: Accepted; the first pose starts at once
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/CalibrationRunStatus'
        '400':
          description: Malformed JSON
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: invalid_json
                  message: trailing characters at line 1 column 44
        '401':
          description: Missing or wrong bearer token
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: unauthorized
                  message: invalid bridge token
        '403':
          description: 'A rig credential: this route needs an operator credential'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: forbidden
                  message: 'credential "lab-arm-1" is a rig credential: this route needs an operator credential'
        '408':
          description: The body did not arrive in time (a client that stalls half-way)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: request_timeout
                  message: the request was not completed in time
        '409':
          description: Rig not connected, busy or calibrating, or e-stop latched
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                estop_latched:
                  value:
                    error:
                      code: estop_latched
                      message: 'the e-stop is latched: reset it (POST /v1/bridge/estop/reset) before starting executions'
                rig_busy:
                  value:
                    error:
                      code: rig_busy
                      field: rig
                      message: 'rig "lab-arm-1" is running calibration 3: stop it first (POST /v1/calibrations/3/stop)'
                rig_not_connected:
                  value:
                    error:
                      code: rig_not_connected
                      field: rig
                      message: rig "lab-arm-1" is not connected
        '413':
          description: Body larger than the server's limit (`--body-limit`)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: payload_too_large
                  message: request body exceeds the limit of 1048576 bytes
        '415':
          description: Missing or non-JSON Content-Type, or a Content-Encoding other than gzip
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                unsupported_media_type:
                  value:
                    error:
                      code: unsupported_media_type
                      message: 'expected a body with Content-Type: application/json'
                unsupported_media_type_Content-Encoding:
                  value:
                    error:
                      code: unsupported_media_type
                      field: Content-Encoding
                      message: Content-Encoding "br" is not supported; send the body uncompressed or as gzip
        '422':
          description: 'Well-formed but invalid or infeasible: `field` names the culprit; A tension outside the rig''s limits (refused, never clamped)'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                infeasible:
                  value:
                    error:
                      code: infeasible
                      field: v_max
                      message: 'stiffness infeasible: no tension within the bounds (lower = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0] N, upper = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0] N) makes the goal that stiff (λ_min(H(v)) ≥ 0.5 N·m/rad); raise v_max, or lower min_stiffness (null: no floor, the paper''s problem)'
                invalid_request:
                  value:
                    error:
                      code: invalid_request
                      field: sample
                      message: unknown field `sample`, expected one of `arm`, `plant`, `robustness`, `start`, `goal`, `method`, `path`, `command_dt`, `terminal`, `arrival_time`, `samples`, `v_max`, `v_min`, `solver`, `min_stiffness`, `max_sensitivity`, `k_e`, `simulate`, `potential` at line 1 column 51
                not_finite:
                  value:
                    error:
                      code: not_finite
                      field: goal[0]
                      message: must be a finite number (number out of range at line 1 column 36)
                out_of_range:
                  value:
                    error:
                      code: out_of_range
                      field: arrival_time
                      message: must be in [0.001, 60] s, got 0
                out_of_range_tensions[4]:
                  value:
                    error:
                      code: out_of_range
                      field: tensions[4]
                      message: 'tensions[4]: tension 5 of 24: tension of muscle m3 is 604.3 N, outside 0..500 N'
                unreachable:
                  value:
                    error:
                      code: unreachable
                      field: goal
                      message: point [0.9, 0] is at distance 0.9000 m from the shoulder; reachable (non-singular) distances are 0.0820..0.5480 m
        '500':
          description: Server fault (details are in the server log, never in the response)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: internal
                  message: internal server error
        '501':
          description: A requested feature is not available in this build
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: not_implemented
                  field: solver
                  message: this solver is not available
        '503':
          description: 'Compute pool and queue full: retry after `Retry-After` seconds; Bridge disabled: no token configured on the server'
          headers:
            Retry-After:
              schema:
                type: integer
              description: Seconds to wait before retrying
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                bridge_disabled:
                  value:
                    error:
                      code: bridge_disabled
                      message: 'the motor bridge is disabled: no bridge token is configured on the server'
                overloaded:
                  value:
                    error:
                      code: overloaded
                      message: all 2 workers are busy and the queue of 64 is full; retry later
        '504':
          description: The computation exceeded the server's limit (`--timeout-ms`)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: timeout
                  message: the computation did not finish within 30000 ms
      security:
      - bridge_token: []
  /v1/calibrations/{id}:
    get:
      tags:
      - bridge
      summary: |-
        One calibration run: its state, the poses measured so far and, once
        completed, the fit.
      operationId: get_calibration
      parameters:
      - name: id
        in: path
        description: Calibration id
        required: true
        schema:
          type: integer
          format: int64
          minimum: 0
      responses:
        '200':
          description: The calibration run
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/CalibrationRunStatus'
        '400':
          description: The calibration run id is not an integer in 0..2⁶⁴
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: bad_request
                  message: the request line or a path parameter is malformed
        '401':
          description: Missing or wrong bearer token
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: unauthorized
                  message: invalid bridge token
        '403':
          description: 'A rig credential: this route needs an operator credential'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: forbidden
                  message: 'credential "lab-arm-1" is a rig credential: this route needs an operator credential'
        '404':
          description: No such calibration run
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: not_found
                  message: no calibration 42
        '503':
          description: 'Bridge disabled: no token configured on the server'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: bridge_disabled
                  message: 'the motor bridge is disabled: no bridge token is configured on the server'
      security:
      - bridge_token: []
  /v1/calibrations/{id}/stop:
    post:
      tags:
      - bridge
      summary: |-
        Stop a calibration run: the current pose is released smoothly and the
        run ends `stopped`, without a fit (its poses stay in its status).
      operationId: stop_calibration
      parameters:
      - name: id
        in: path
        description: Calibration id
        required: true
        schema:
          type: integer
          format: int64
          minimum: 0
      responses:
        '202':
          description: Stop requested (or already ended)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/CalibrationRunStatus'
        '400':
          description: The calibration run id is not an integer in 0..2⁶⁴
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: bad_request
                  message: the request line or a path parameter is malformed
        '401':
          description: Missing or wrong bearer token
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: unauthorized
                  message: invalid bridge token
        '403':
          description: 'A rig credential: this route needs an operator credential'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: forbidden
                  message: 'credential "lab-arm-1" is a rig credential: this route needs an operator credential'
        '404':
          description: No such calibration run
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: not_found
                  message: no calibration 42
        '503':
          description: 'Bridge disabled: no token configured on the server'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: bridge_disabled
                  message: 'the motor bridge is disabled: no bridge token is configured on the server'
      security:
      - bridge_token: []
  /v1/defaults:
    get:
      tags:
      - presets
      summary: |-
        The default arm (Table 1) and muscle arrangement (docs/model.md §6), exactly
        as a request's `arm` field would carry them: edit and send back.
      operationId: defaults
      responses:
        '200':
          description: The default `arm`
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ArmSpec'
  /v1/executions:
    get:
      tags:
      - bridge
      summary: Executions, newest first, from the journal (`?rig=ID`, `?limit=N` ≤ 1000).
      operationId: list_executions
      parameters:
      - name: rig
        in: query
        description: Only this rig
        required: false
        schema:
          type: string
      - name: limit
        in: query
        description: At most this many (default 100, max 1000)
        required: false
        schema:
          type: integer
          minimum: 0
      responses:
        '200':
          description: Executions
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ExecutionList'
        '401':
          description: Missing or wrong bearer token
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: unauthorized
                  message: invalid bridge token
        '403':
          description: 'A rig credential: this route needs an operator credential'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: forbidden
                  message: 'credential "lab-arm-1" is a rig credential: this route needs an operator credential'
        '422':
          description: Invalid query
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: out_of_range
                  field: limit
                  message: limit must be 1..1000
        '503':
          description: 'Bridge disabled: no token configured on the server'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: bridge_disabled
                  message: 'the motor bridge is disabled: no bridge token is configured on the server'
      security:
      - bridge_token: []
    post:
      tags:
      - bridge
      summary: |-
        Run a tension command on a rig: ramp from the rig's current set-point,
        hold (or follow a tracking command, then hold its terminal tension),
        release to its safe set-point, streamed at `rate_hz`.
      description: |-
        Give `tension` (a plan response's), `plan` (a plan request, planned
        first; a tracking plan's `command` is streamed) or `command` (a tracking
        plan response's). A target or command outside the rig's limits, or a
        command faster than its slew limit, is refused (422), never clamped or
        smoothed.
      operationId: create_execution
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/ExecutionRequest'
        required: true
      responses:
        '201':
          description: Accepted; streaming starts at once
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ExecutionStatus'
        '400':
          description: Malformed JSON
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: invalid_json
                  message: trailing characters at line 1 column 44
        '401':
          description: Missing or wrong bearer token
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: unauthorized
                  message: invalid bridge token
        '403':
          description: 'A rig credential: this route needs an operator credential'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: forbidden
                  message: 'credential "lab-arm-1" is a rig credential: this route needs an operator credential'
        '408':
          description: The body did not arrive in time (a client that stalls half-way)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: request_timeout
                  message: the request was not completed in time
        '409':
          description: Rig not connected, busy, or e-stop latched
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                estop_latched:
                  value:
                    error:
                      code: estop_latched
                      message: 'the e-stop is latched: reset it (POST /v1/bridge/estop/reset) before starting executions'
                rig_busy:
                  value:
                    error:
                      code: rig_busy
                      field: rig
                      message: rig "lab-arm-1" is busy with execution 7
                rig_not_connected:
                  value:
                    error:
                      code: rig_not_connected
                      field: rig
                      message: rig "lab-arm-1" is not connected
        '413':
          description: Body larger than the server's limit (`--body-limit`)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: payload_too_large
                  message: request body exceeds the limit of 1048576 bytes
        '415':
          description: Missing or non-JSON Content-Type, or a Content-Encoding other than gzip
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                unsupported_media_type:
                  value:
                    error:
                      code: unsupported_media_type
                      message: 'expected a body with Content-Type: application/json'
                unsupported_media_type_Content-Encoding:
                  value:
                    error:
                      code: unsupported_media_type
                      field: Content-Encoding
                      message: Content-Encoding "br" is not supported; send the body uncompressed or as gzip
        '422':
          description: 'Well-formed but invalid or infeasible: `field` names the culprit; Target outside the rig''s limits (refused, never clamped), or an invalid rate or duration; A tracking command the rig cannot follow as it is (malformed, a value outside its limits, or faster than its slew limit between frames): refused, never smoothed'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                infeasible:
                  value:
                    error:
                      code: infeasible
                      field: v_max
                      message: 'stiffness infeasible: no tension within the bounds (lower = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0] N, upper = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0] N) makes the goal that stiff (λ_min(H(v)) ≥ 0.5 N·m/rad); raise v_max, or lower min_stiffness (null: no floor, the paper''s problem)'
                invalid_request:
                  value:
                    error:
                      code: invalid_request
                      field: sample
                      message: unknown field `sample`, expected one of `arm`, `plant`, `robustness`, `start`, `goal`, `method`, `path`, `command_dt`, `terminal`, `arrival_time`, `samples`, `v_max`, `v_min`, `solver`, `min_stiffness`, `max_sensitivity`, `k_e`, `simulate`, `potential` at line 1 column 51
                invalid_request_command.t[3]:
                  value:
                    error:
                      code: invalid_request
                      field: command.t[3]
                      message: 'command.t[3]: 0.02 s does not come after t[2] = 0.02 s: instants must increase'
                not_finite:
                  value:
                    error:
                      code: not_finite
                      field: goal[0]
                      message: must be a finite number (number out of range at line 1 column 36)
                out_of_range:
                  value:
                    error:
                      code: out_of_range
                      field: arrival_time
                      message: must be in [0.001, 60] s, got 0
                out_of_range_command.terminal:
                  value:
                    error:
                      code: out_of_range
                      field: command.terminal
                      message: 'command.terminal: m2 would change at 51285.1 N/s between the command''s frames at t = 0.5 s and 0.502 s (500 Hz), above the execution''s slew limit of 1800.0 N/s; refused rather than smoothed'
                out_of_range_tension:
                  value:
                    error:
                      code: out_of_range
                      field: tension
                      message: 'tension: target of muscle m3 is 604.3 N, outside 0..500 N'
                unreachable:
                  value:
                    error:
                      code: unreachable
                      field: goal
                      message: point [0.9, 0] is at distance 0.9000 m from the shoulder; reachable (non-singular) distances are 0.0820..0.5480 m
        '500':
          description: Server fault (details are in the server log, never in the response)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: internal
                  message: internal server error
        '501':
          description: A requested feature is not available in this build
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: not_implemented
                  field: solver
                  message: this solver is not available
        '503':
          description: 'Compute pool and queue full: retry after `Retry-After` seconds; Bridge disabled: no token configured on the server'
          headers:
            Retry-After:
              schema:
                type: integer
              description: Seconds to wait before retrying
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                bridge_disabled:
                  value:
                    error:
                      code: bridge_disabled
                      message: 'the motor bridge is disabled: no bridge token is configured on the server'
                overloaded:
                  value:
                    error:
                      code: overloaded
                      message: all 2 workers are busy and the queue of 64 is full; retry later
        '504':
          description: The computation exceeded the server's limit (`--timeout-ms`)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: timeout
                  message: the computation did not finish within 30000 ms
      security:
      - bridge_token: []
  /v1/executions/{id}:
    get:
      tags:
      - bridge
      summary: 'One execution: state, frames sent, timing, reason.'
      operationId: get_execution
      parameters:
      - name: id
        in: path
        description: Execution id
        required: true
        schema:
          type: integer
          format: int64
          minimum: 0
      responses:
        '200':
          description: The execution
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ExecutionStatus'
        '400':
          description: The execution id is not an integer in 0..2⁶⁴
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: bad_request
                  message: the request line or a path parameter is malformed
        '401':
          description: Missing or wrong bearer token
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: unauthorized
                  message: invalid bridge token
        '403':
          description: 'A rig credential: this route needs an operator credential'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: forbidden
                  message: 'credential "lab-arm-1" is a rig credential: this route needs an operator credential'
        '404':
          description: No such execution
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: not_found
                  message: no execution 42
        '503':
          description: 'Bridge disabled: no token configured on the server'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: bridge_disabled
                  message: 'the motor bridge is disabled: no bridge token is configured on the server'
      security:
      - bridge_token: []
  /v1/executions/{id}/frames:
    get:
      tags:
      - bridge
      summary: |-
        Every frame the server sent for an execution, from the journal (what
        the motors were told, before the controller PC's own limits).
      operationId: execution_frames
      parameters:
      - name: id
        in: path
        description: Execution id
        required: true
        schema:
          type: integer
          format: int64
          minimum: 0
      responses:
        '200':
          description: Frames in order
          content:
            application/json:
              schema:
                type: array
                items:
                  $ref: '#/components/schemas/Frame'
        '400':
          description: The execution id is not an integer in 0..2⁶⁴
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: bad_request
                  message: the request line or a path parameter is malformed
        '401':
          description: Missing or wrong bearer token
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: unauthorized
                  message: invalid bridge token
        '403':
          description: 'A rig credential: this route needs an operator credential'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: forbidden
                  message: 'credential "lab-arm-1" is a rig credential: this route needs an operator credential'
        '404':
          description: No such execution
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: not_found
                  message: no execution 42
        '503':
          description: 'Bridge disabled: no token configured on the server'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: bridge_disabled
                  message: 'the motor bridge is disabled: no bridge token is configured on the server'
      security:
      - bridge_token: []
  /v1/executions/{id}/stop:
    post:
      tags:
      - bridge
      summary: |-
        Stop an execution: release smoothly from where it is to the safe
        set-point (state `stopped` once released).
      operationId: stop_execution
      parameters:
      - name: id
        in: path
        description: Execution id
        required: true
        schema:
          type: integer
          format: int64
          minimum: 0
      responses:
        '202':
          description: Stop requested (or already ended)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ExecutionStatus'
        '400':
          description: The execution id is not an integer in 0..2⁶⁴
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: bad_request
                  message: the request line or a path parameter is malformed
        '401':
          description: Missing or wrong bearer token
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: unauthorized
                  message: invalid bridge token
        '403':
          description: 'A rig credential: this route needs an operator credential'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: forbidden
                  message: 'credential "lab-arm-1" is a rig credential: this route needs an operator credential'
        '404':
          description: No such execution
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: not_found
                  message: no execution 42
        '503':
          description: 'Bridge disabled: no token configured on the server'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: bridge_disabled
                  message: 'the motor bridge is disabled: no bridge token is configured on the server'
      security:
      - bridge_token: []
  /v1/plan:
    post:
      tags:
      - planning
      summary: |-
        Plan a motion: the tension `v` that makes `goal` a stable equilibrium
        (Eqs. 10–14) and, for `method: shaped`, shapes the path towards the
        cubic desired path (Eqs. 15–26); optionally simulated and with a
        potential grid.
      operationId: plan
      requestBody:
        description: Only `start` and `goal` are required; every other field has the paper's default.
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/PlanRequest'
            examples:
              conventional:
                summary: Conventional PTP control, k_e = 50·1 (Eq. 28), no simulation
                value:
                  goal:
                  - -0.2
                  - 0.2
                  method: conventional
                  simulate: false
                  start:
                  - 0.2
                  - 0.4
              fig4:
                summary: Fig. 4 of the paper, shaped
                value:
                  arrival_time: 0.5
                  goal:
                  - -0.2
                  - 0.2
                  method: shaped
                  samples: 4
                  simulate:
                    dt: 0.01
                    duration: 3.0
                  start:
                  - 0.2
                  - 0.4
                  v_max: 500.0
        required: true
      responses:
        '200':
          description: The plan
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/PlanResponse'
        '400':
          description: Malformed JSON
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: invalid_json
                  message: trailing characters at line 1 column 44
        '408':
          description: The body did not arrive in time (a client that stalls half-way)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: request_timeout
                  message: the request was not completed in time
        '413':
          description: Body larger than the server's limit (`--body-limit`)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: payload_too_large
                  message: request body exceeds the limit of 1048576 bytes
        '415':
          description: Missing or non-JSON Content-Type, or a Content-Encoding other than gzip
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                unsupported_media_type:
                  value:
                    error:
                      code: unsupported_media_type
                      message: 'expected a body with Content-Type: application/json'
                unsupported_media_type_Content-Encoding:
                  value:
                    error:
                      code: unsupported_media_type
                      field: Content-Encoding
                      message: Content-Encoding "br" is not supported; send the body uncompressed or as gzip
        '422':
          description: 'Well-formed but invalid or infeasible: `field` names the culprit'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                infeasible:
                  value:
                    error:
                      code: infeasible
                      field: v_max
                      message: 'stiffness infeasible: no tension within the bounds (lower = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0] N, upper = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0] N) makes the goal that stiff (λ_min(H(v)) ≥ 0.5 N·m/rad); raise v_max, or lower min_stiffness (null: no floor, the paper''s problem)'
                invalid_request:
                  value:
                    error:
                      code: invalid_request
                      field: sample
                      message: unknown field `sample`, expected one of `arm`, `plant`, `robustness`, `start`, `goal`, `method`, `path`, `command_dt`, `terminal`, `arrival_time`, `samples`, `v_max`, `v_min`, `solver`, `min_stiffness`, `max_sensitivity`, `k_e`, `simulate`, `potential` at line 1 column 51
                not_finite:
                  value:
                    error:
                      code: not_finite
                      field: goal[0]
                      message: must be a finite number (number out of range at line 1 column 36)
                out_of_range:
                  value:
                    error:
                      code: out_of_range
                      field: arrival_time
                      message: must be in [0.001, 60] s, got 0
                unreachable:
                  value:
                    error:
                      code: unreachable
                      field: goal
                      message: point [0.9, 0] is at distance 0.9000 m from the shoulder; reachable (non-singular) distances are 0.0820..0.5480 m
        '500':
          description: Server fault (details are in the server log, never in the response)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: internal
                  message: internal server error
        '501':
          description: A requested feature is not available in this build
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: not_implemented
                  field: solver
                  message: this solver is not available
        '503':
          description: 'Compute pool and queue full: retry after `Retry-After` seconds'
          headers:
            Retry-After:
              schema:
                type: integer
              description: Seconds to wait before retrying
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: overloaded
                  message: all 2 workers are busy and the queue of 64 is full; retry later
        '504':
          description: The computation exceeded the server's limit (`--timeout-ms`)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: timeout
                  message: the computation did not finish within 30000 ms
  /v1/plot/{kind}:
    post:
      tags:
      - planning
      summary: |-
        Draw a figure: the request is planned with every method (shaped,
        conventional with `k_e` as given or `50·1`, and tracking) and drawn as
        `path` (end-point paths with the arm and its muscles, Figs. 4/8),
        `timeseries` (x and y against time with the 5% band, Figs. 5/9),
        `tension` (the constant tensions against `v_min`/`v_max`, Figs. 6/10,
        and the tracking command `α(t)` per muscle with its terminal hold) or
        `potential` (the potential field of Eq. 14 with the paths, Figs. 7/11).
        The request's `method` must plan (or the answer is its error); another
        method that cannot is left out, the figure says why, and the
        `musculoplan-omitted-method` header names it with its error code. The
        simulation is run even if the request turns it off; the potential figure
        uses the request's grid (capped at 120 points per axis) or a default box
        around start and goal.
        `robustness` runs the request's `robustness` study exactly as
        `POST /v1/robustness` does (same validation, bounds and seeded plants,
        taking every worker of the pool) and draws each plant's end point around
        the goal with the linearised drift circle, and the distribution of the
        final error with its p50 and p90.
      operationId: plot
      parameters:
      - name: kind
        in: path
        description: Which figure
        required: true
        schema:
          type: string
          description: The figures the service draws.
          enum:
          - path
          - timeseries
          - tension
          - potential
          - robustness
        example: path
      requestBody:
        description: The same body as `POST /v1/plan`; its `method` must plan, and every other method that plans is drawn beside it. Kind `robustness` takes the body of `POST /v1/robustness` (its `robustness` object, all fields defaulted, and no `plant`); the other kinds refuse a `robustness` object, as a plan does.
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/PlanRequest'
            example:
              arrival_time: 0.5
              goal:
              - -0.2
              - 0.2
              samples: 4
              start:
              - 0.2
              - 0.4
              v_max: 500.0
        required: true
      responses:
        '200':
          description: 'The figure: SVG 1.1, text in sans-serif, no raster images'
          content:
            image/svg+xml:
              schema:
                type: string
        '400':
          description: Malformed JSON
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: invalid_json
                  message: trailing characters at line 1 column 44
        '404':
          description: No such figure
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: not_found
                  field: kind
                  message: unknown plot kind `fig7`; expected one of path, timeseries, tension, potential, robustness
        '408':
          description: The body did not arrive in time (a client that stalls half-way)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: request_timeout
                  message: the request was not completed in time
        '413':
          description: Body larger than the server's limit (`--body-limit`)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: payload_too_large
                  message: request body exceeds the limit of 1048576 bytes
        '415':
          description: Missing or non-JSON Content-Type, or a Content-Encoding other than gzip
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                unsupported_media_type:
                  value:
                    error:
                      code: unsupported_media_type
                      message: 'expected a body with Content-Type: application/json'
                unsupported_media_type_Content-Encoding:
                  value:
                    error:
                      code: unsupported_media_type
                      field: Content-Encoding
                      message: Content-Encoding "br" is not supported; send the body uncompressed or as gzip
        '422':
          description: 'Well-formed but invalid or infeasible: `field` names the culprit'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                infeasible:
                  value:
                    error:
                      code: infeasible
                      field: v_max
                      message: 'stiffness infeasible: no tension within the bounds (lower = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0] N, upper = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0] N) makes the goal that stiff (λ_min(H(v)) ≥ 0.5 N·m/rad); raise v_max, or lower min_stiffness (null: no floor, the paper''s problem)'
                invalid_request:
                  value:
                    error:
                      code: invalid_request
                      field: sample
                      message: unknown field `sample`, expected one of `arm`, `plant`, `robustness`, `start`, `goal`, `method`, `path`, `command_dt`, `terminal`, `arrival_time`, `samples`, `v_max`, `v_min`, `solver`, `min_stiffness`, `max_sensitivity`, `k_e`, `simulate`, `potential` at line 1 column 51
                not_finite:
                  value:
                    error:
                      code: not_finite
                      field: goal[0]
                      message: must be a finite number (number out of range at line 1 column 36)
                out_of_range:
                  value:
                    error:
                      code: out_of_range
                      field: arrival_time
                      message: must be in [0.001, 60] s, got 0
                unreachable:
                  value:
                    error:
                      code: unreachable
                      field: goal
                      message: point [0.9, 0] is at distance 0.9000 m from the shoulder; reachable (non-singular) distances are 0.0820..0.5480 m
        '500':
          description: Server fault (details are in the server log, never in the response)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: internal
                  message: internal server error
        '501':
          description: A requested feature is not available in this build
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: not_implemented
                  field: solver
                  message: this solver is not available
        '503':
          description: 'Compute pool and queue full: retry after `Retry-After` seconds'
          headers:
            Retry-After:
              schema:
                type: integer
              description: Seconds to wait before retrying
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: overloaded
                  message: all 2 workers are busy and the queue of 64 is full; retry later
        '504':
          description: The computation exceeded the server's limit (`--timeout-ms`)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: timeout
                  message: the computation did not finish within 30000 ms
  /v1/potential:
    post:
      tags:
      - planning
      summary: |-
        Evaluate `P(θ) = (q(θ) − q(θd))ᵀ v` (Eq. 14) over a task-space grid, at
        `θ = IK(x, y)`; unreachable cells are `null`. The request is a plan
        request whose `potential` field is required; `v` is the tension the
        plan would command. Nothing is simulated.
      operationId: potential
      requestBody:
        description: A plan request with `potential` set (422 naming `potential` otherwise).
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/PlanRequest'
            example:
              goal:
              - -0.2
              - 0.2
              method: conventional
              potential:
                resolution:
                - 91
                - 56
                x:
                - -0.45
                - 0.45
                y:
                - 0.0
                - 0.55
              start:
              - 0.2
              - 0.4
        required: true
      responses:
        '200':
          description: 'The grid: `values[row][col]` = P at (x[col], y[row]) [J]'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/PotentialGrid'
        '400':
          description: Malformed JSON
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: invalid_json
                  message: trailing characters at line 1 column 44
        '408':
          description: The body did not arrive in time (a client that stalls half-way)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: request_timeout
                  message: the request was not completed in time
        '413':
          description: Body larger than the server's limit (`--body-limit`)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: payload_too_large
                  message: request body exceeds the limit of 1048576 bytes
        '415':
          description: Missing or non-JSON Content-Type, or a Content-Encoding other than gzip
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                unsupported_media_type:
                  value:
                    error:
                      code: unsupported_media_type
                      message: 'expected a body with Content-Type: application/json'
                unsupported_media_type_Content-Encoding:
                  value:
                    error:
                      code: unsupported_media_type
                      field: Content-Encoding
                      message: Content-Encoding "br" is not supported; send the body uncompressed or as gzip
        '422':
          description: 'Well-formed but invalid or infeasible: `field` names the culprit'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                infeasible:
                  value:
                    error:
                      code: infeasible
                      field: v_max
                      message: 'stiffness infeasible: no tension within the bounds (lower = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0] N, upper = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0] N) makes the goal that stiff (λ_min(H(v)) ≥ 0.5 N·m/rad); raise v_max, or lower min_stiffness (null: no floor, the paper''s problem)'
                invalid_request:
                  value:
                    error:
                      code: invalid_request
                      field: sample
                      message: unknown field `sample`, expected one of `arm`, `plant`, `robustness`, `start`, `goal`, `method`, `path`, `command_dt`, `terminal`, `arrival_time`, `samples`, `v_max`, `v_min`, `solver`, `min_stiffness`, `max_sensitivity`, `k_e`, `simulate`, `potential` at line 1 column 51
                not_finite:
                  value:
                    error:
                      code: not_finite
                      field: goal[0]
                      message: must be a finite number (number out of range at line 1 column 36)
                out_of_range:
                  value:
                    error:
                      code: out_of_range
                      field: arrival_time
                      message: must be in [0.001, 60] s, got 0
                unreachable:
                  value:
                    error:
                      code: unreachable
                      field: goal
                      message: point [0.9, 0] is at distance 0.9000 m from the shoulder; reachable (non-singular) distances are 0.0820..0.5480 m
        '500':
          description: Server fault (details are in the server log, never in the response)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: internal
                  message: internal server error
        '501':
          description: A requested feature is not available in this build
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: not_implemented
                  field: solver
                  message: this solver is not available
        '503':
          description: 'Compute pool and queue full: retry after `Retry-After` seconds'
          headers:
            Retry-After:
              schema:
                type: integer
              description: Seconds to wait before retrying
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: overloaded
                  message: all 2 workers are busy and the queue of 64 is full; retry later
        '504':
          description: The computation exceeded the server's limit (`--timeout-ms`)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: timeout
                  message: the computation did not finish within 30000 ms
  /v1/robustness:
    post:
      tags:
      - planning
      summary: |-
        Plan once per method on `arm`, draw `robustness.samples` random plants
        around it (seeded: the same seed gives the same plants), run each
        method's tension on each plant as `POST /v1/plan` with that `plant`
        would, and summarise final error, bulge, path error and settling time.
        With `?figure=true` the response also carries the study's figure, drawn
        from the same plants (one study, not two requests).
        The study takes every worker of the study lane at once (it computes its
        plants in parallel), so a full lane answers 503 rather than stalling;
        plans on the small lane are not kept waiting.
      operationId: robustness
      parameters:
      - name: figure
        in: query
        description: |-
          Also draw the study's figure (`POST /v1/plot/robustness`'s SVG)
          from the same plants, in the response's `figure`.
        required: false
        schema:
          type: boolean
      requestBody:
        description: A plan request with a `robustness` object (all of its fields have defaults); `plant` is not allowed (the study draws the plants).
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/PlanRequest'
            example:
              goal:
              - -0.2
              - 0.2
              robustness:
                perturbation:
                  attachment: 0.0005
                samples: 200
                seed: 7
              start:
              - 0.2
              - 0.4
        required: true
      responses:
        '200':
          description: The study (with `?figure=true`, and its figure)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/StudyResponse'
        '400':
          description: Malformed JSON
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: invalid_json
                  message: trailing characters at line 1 column 44
        '408':
          description: The body did not arrive in time (a client that stalls half-way)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: request_timeout
                  message: the request was not completed in time
        '413':
          description: Body larger than the server's limit (`--body-limit`)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: payload_too_large
                  message: request body exceeds the limit of 1048576 bytes
        '415':
          description: Missing or non-JSON Content-Type, or a Content-Encoding other than gzip
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                unsupported_media_type:
                  value:
                    error:
                      code: unsupported_media_type
                      message: 'expected a body with Content-Type: application/json'
                unsupported_media_type_Content-Encoding:
                  value:
                    error:
                      code: unsupported_media_type
                      field: Content-Encoding
                      message: Content-Encoding "br" is not supported; send the body uncompressed or as gzip
        '422':
          description: 'Well-formed but invalid or infeasible: `field` names the culprit'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              examples:
                infeasible:
                  value:
                    error:
                      code: infeasible
                      field: v_max
                      message: 'stiffness infeasible: no tension within the bounds (lower = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0] N, upper = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0] N) makes the goal that stiff (λ_min(H(v)) ≥ 0.5 N·m/rad); raise v_max, or lower min_stiffness (null: no floor, the paper''s problem)'
                invalid_request:
                  value:
                    error:
                      code: invalid_request
                      field: sample
                      message: unknown field `sample`, expected one of `arm`, `plant`, `robustness`, `start`, `goal`, `method`, `path`, `command_dt`, `terminal`, `arrival_time`, `samples`, `v_max`, `v_min`, `solver`, `min_stiffness`, `max_sensitivity`, `k_e`, `simulate`, `potential` at line 1 column 51
                not_finite:
                  value:
                    error:
                      code: not_finite
                      field: goal[0]
                      message: must be a finite number (number out of range at line 1 column 36)
                out_of_range:
                  value:
                    error:
                      code: out_of_range
                      field: arrival_time
                      message: must be in [0.001, 60] s, got 0
                unreachable:
                  value:
                    error:
                      code: unreachable
                      field: goal
                      message: point [0.9, 0] is at distance 0.9000 m from the shoulder; reachable (non-singular) distances are 0.0820..0.5480 m
        '500':
          description: Server fault (details are in the server log, never in the response)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: internal
                  message: internal server error
        '501':
          description: A requested feature is not available in this build
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: not_implemented
                  field: solver
                  message: this solver is not available
        '503':
          description: 'Compute pool and queue full: retry after `Retry-After` seconds'
          headers:
            Retry-After:
              schema:
                type: integer
              description: Seconds to wait before retrying
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: overloaded
                  message: all 2 workers are busy and the queue of 64 is full; retry later
        '504':
          description: The computation exceeded the server's limit (`--timeout-ms`)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: timeout
                  message: the computation did not finish within 30000 ms
  /v1/scenarios:
    get:
      tags:
      - presets
      summary: |-
        The paper's scenarios (docs/model.md §16): `fig4` and `table3-a` ..
        `table3-h`, each a plan request ready to `POST /v1/plan`.
      operationId: list
      responses:
        '200':
          description: Preset name → plan request
          content:
            application/json:
              schema:
                type: object
                additionalProperties:
                  $ref: '#/components/schemas/PlanRequest'
                propertyNames:
                  type: string
  /v1/scenarios/{name}:
    get:
      tags:
      - presets
      summary: One scenario's request, ready to `POST /v1/plan`.
      operationId: get
      parameters:
      - name: name
        in: path
        description: Preset name
        required: true
        schema:
          type: string
        example: fig4
      responses:
        '200':
          description: The preset's plan request
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/PlanRequest'
        '404':
          description: No such preset
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: not_found
                  field: name
                  message: 'no scenario `fig5`; known: fig4, table3-a, table3-b, table3-c, table3-d, table3-e, table3-f, table3-g, table3-h'
components:
  schemas:
    ArmSpec:
      type: object
      description: Arm parameters and muscle arrangement.
      properties:
        elbow:
          oneOf:
          - $ref: '#/components/schemas/Elbow'
            description: Inverse-kinematics branch; omitted → `positive` (θ2 > 0).
          - type: 'null'
        links:
          type:
          - array
          - 'null'
          items:
            $ref: '#/components/schemas/LinkSpec'
          description: Link 1 and link 2 (Table 1); omitted → the paper's.
          maxItems: 2
          minItems: 2
        muscles:
          type:
          - array
          - 'null'
          items:
            $ref: '#/components/schemas/MuscleSpec'
          description: Exactly six muscles m1..m6; omitted → the default arrangement.
      additionalProperties: false
    AttachmentSpec:
      type: object
      description: A point fixed on a body.
      required:
      - body
      - at
      properties:
        at:
          type: array
          items:
            type: number
            format: double
          description: '`[along, perpendicular]` in the body''s frame [m].'
          maxItems: 2
          minItems: 2
        body:
          type: integer
          format: int32
          description: 0 = base, 1 = link 1 (frame at the shoulder), 2 = link 2 (frame at the elbow).
          maximum: 2
          minimum: 0
      additionalProperties: false
    AttachmentStd:
      type: object
      description: Standard deviations of one muscle's attachment coordinates.
      required:
      - name
      - origin
      - insertion
      properties:
        insertion:
          type: array
          items:
            type: number
            format: double
          description: σ of the insertion's `[along, perpendicular]` coordinates [m].
        name:
          type: string
          description: The muscle's name in `arm.muscles`.
        origin:
          type: array
          items:
            type: number
            format: double
          description: σ of the origin's `[along, perpendicular]` coordinates [m].
    Backend:
      type: string
      description: |-
        The implementation that produced an optimiser answer (the `backend` of
        an optimiser report).
      enum:
      - dense_ipm
      - clarabel
      - nelder_mead
    BatchRequest:
      type: object
      description: A list of plan requests.
      required:
      - requests
      properties:
        requests:
          type: array
          items:
            $ref: '#/components/schemas/PlanRequest'
          description: 1 to 64 plan requests, each exactly what `POST /v1/plan` accepts.
          maxItems: 64
          minItems: 1
      additionalProperties: false
    BatchResponse:
      type: object
      description: One answer per request, in request order.
      required:
      - results
      properties:
        results:
          type: array
          items:
            $ref: '#/components/schemas/BatchResult'
          description: |-
            `results[i]` answers `requests[i]`: the body `POST /v1/plan` would
            return for it, a plan or an error object.
    BatchResult:
      oneOf:
      - $ref: '#/components/schemas/PlanResponse'
        description: The plan.
      - $ref: '#/components/schemas/ErrorBody'
        description: Why this request failed (the others are unaffected).
      description: The outcome of one request of a batch.
    Bound:
      oneOf:
      - type: number
        format: double
        description: The same bound for all six muscles [N].
      - type: array
        items:
          type: number
          format: double
        description: One bound per muscle, m1..m6 [N].
        maxItems: 6
        minItems: 6
      description: 'A tension bound: the same for every muscle, or one per muscle (m1..m6).'
    BridgeStatus:
      type: object
      description: '`GET /v1/bridge`.'
      required:
      - estop
      - rigs
      properties:
        estop:
          type: boolean
          description: Whether the e-stop is latched (new executions are refused).
        rigs:
          type: array
          items:
            $ref: '#/components/schemas/RigStatus'
          description: Connected rigs.
    CalibrateRequest:
      type: object
      description: |-
        A calibration: measured rest poses of the rig under known constant
        tensions, fitted for the 24 attachment coordinates of `arm.muscles`.
      required:
      - measurements
      - noise
      properties:
        arm:
          oneOf:
          - $ref: '#/components/schemas/ArmSpec'
            description: |-
              The nominal arm (the model before calibration): links (held fixed),
              muscles (the prior mean of the fit and where it starts) and elbow
              branch (for converting measured points to joints); omitted → the
              default arm.
          - type: 'null'
        fit:
          $ref: '#/components/schemas/FitSpec'
          description: What to fit.
        measurements:
          type: array
          items:
            $ref: '#/components/schemas/Measurement'
          description: |-
            The rest poses, 10 to 1,000: each a tension and the pose it came to
            rest at, measured once.
        noise:
          $ref: '#/components/schemas/NoiseSpec'
          description: |-
            Standard deviation of the measurement noise, one value per kind of
            pose the measurements give (and only for those).
        prior_sigma:
          type: number
          format: double
          description: |-
            Standard deviation of the prior on every attachment coordinate
            about its nominal value [m], in [1e-6, 0.1]: how well the rig was
            built to its model.
          default: 0.002
          maximum: 0.1
          minimum: 1e-6
      additionalProperties: false
    CalibrateResponse:
      type: object
      description: The fitted arrangement and how well the measurements determine it.
      required:
      - arm
      - std
      - observability
      - residuals
      - rejected
      - iterations
      - status
      properties:
        arm:
          $ref: '#/components/schemas/ArmSpec'
          description: |-
            The fitted arm: the request's links and elbow with the fitted
            muscles, ready to send as a plan's `arm`.
        iterations:
          type: integer
          format: int32
          description: |-
            Levenberg–Marquardt iterations, over every pass of the robust fit
            and of the final one.
          minimum: 0
        observability:
          $ref: '#/components/schemas/Observability'
          description: What the measurements determine, apart from the prior.
        outliers:
          type: array
          items:
            $ref: '#/components/schemas/Outlier'
          description: |-
            Measurements left out of the fit because their residual is beyond
            what the noise explains (found by a robust fit; the answer is the
            fit of the others), by index; absent (in a stored result) means none.
        reason:
          type:
          - string
          - 'null'
          description: Why `status` is `collapsed` or `far_from_prior`; absent otherwise.
        rejected:
          type: array
          items:
            $ref: '#/components/schemas/Rejected'
          description: |-
            Measurements left out of the fit because their pose is not a stable
            rest pose of the fitted model, by index.
        residuals:
          type: array
          items:
            $ref: '#/components/schemas/Residual'
          description: One per measurement, in request order (rejected ones included).
        status:
          $ref: '#/components/schemas/FitStatus'
          description: |-
            `converged`; `max_iterations` when the fit or its reweighting did not
            settle; `collapsed` or `far_from_prior` when it settled on an arm not
            to be trusted (`reason` says why).
        std:
          type: array
          items:
            $ref: '#/components/schemas/AttachmentStd'
          description: |-
            Posterior standard deviation of each attachment coordinate [m], from
            the Gauss–Newton information of the measurements and the prior.
    CalibrationList:
      type: object
      description: '`GET /v1/calibrations`.'
      required:
      - calibrations
      properties:
        calibrations:
          type: array
          items:
            $ref: '#/components/schemas/CalibrationRunStatus'
          description: Newest first.
    CalibrationRunRequest:
      type: object
      description: |-
        A calibration to run on a rig: the tensions to apply (given, or
        designed on the server from `experiment`), how to decide the rig is at
        rest, and the fit's prior and noise.
      required:
      - rig
      properties:
        arm:
          oneOf:
          - $ref: '#/components/schemas/ArmSpec'
            description: |-
              The nominal arm: the prior of the fit, and the arm `experiment`
              designs on when it has no `arm` of its own; omitted → the default arm.
          - type: 'null'
        experiment:
          oneOf:
          - $ref: '#/components/schemas/ExperimentRequest'
            description: |-
              Design the tensions on the server (as `POST /v1/calibrate/experiment`
              would); exactly one of `experiment` and `tensions`.
          - type: 'null'
        fit:
          $ref: '#/components/schemas/FitSpec'
          description: What to fit.
        noise:
          $ref: '#/components/schemas/NoiseSpec'
          description: |-
            Noise of one reading of the rig's pose: exactly one of `joints`
            [rad] (the fit uses the reported joints) and `point` [m] (the
            reported end point); the fit divides it by √`samples_per_pose`.
        prior_sigma:
          type: number
          format: double
          description: σ of the prior on every attachment coordinate [m], in [1e-6, 0.1].
          default: 0.002
          maximum: 0.1
          minimum: 1e-6
        ramp:
          type: number
          format: double
          description: Ramp to each tension [s].
          default: 0.3
          maximum: 60
          minimum: 0
        rate_hz:
          type: number
          format: double
          description: Set-point rate of each pose's execution [Hz].
          default: 100.0
          maximum: 1000
          minimum: 1
        release:
          type: number
          format: double
          description: |-
            Release after each pose [s]: the release scales the tension
            towards the safe set-point.
          default: 0.3
          maximum: 60
          minimum: 0
        rest_speed:
          type: number
          format: double
          description: |-
            Joint speed below which the rig counts as at rest [rad/s]; three
            readings in a row below it start the sampling.
          default: 0.005
          maximum: 1
          exclusiveMinimum: 0
        rig:
          type: string
          description: Rig id (its controller PC must be connected and report its pose).
        samples_per_pose:
          type: integer
          format: int32
          description: |-
            Distinct readings of the rig's pose averaged per rest pose, once it
            is at rest.
          default: 5
          maximum: 100
          minimum: 1
        settle:
          type: number
          format: double
          description: |-
            Longest hold of one tension before its pose is taken anyway [s]; a
            pose taken before the rig came to rest is reported and left out of
            the fit.
          default: 10.0
          maximum: 120
          exclusiveMinimum: 0
        tensions:
          type:
          - array
          - 'null'
          items:
            type: array
            items:
              type: number
              format: double
          description: |-
            The tensions to apply, in order, m1..m6 [N], 10 to 200 of them,
            each within the rig's limits.
      additionalProperties: false
      example:
        experiment:
          count: 24
          seed: 1
          v_max: 300
          v_min: 10
        noise:
          joints: 0.0017
        rig: rig-1
        samples_per_pose: 5
        settle: 10
    CalibrationRunStatus:
      type: object
      description: |-
        A calibration run: its progress, the poses measured so far, and the
        fit once completed.
      required:
      - id
      - rig
      - state
      - created
      - tensions
      - poses
      properties:
        created:
          type: number
          format: double
          description: Created [s since the Unix epoch].
        ended:
          type:
          - number
          - 'null'
          format: double
          description: Ended [s since the Unix epoch].
        execution:
          type:
          - integer
          - 'null'
          format: int64
          description: The execution holding the current pose.
          minimum: 0
        id:
          type: integer
          format: int64
          description: Calibration id.
          minimum: 0
        poses:
          type: array
          items:
            $ref: '#/components/schemas/MeasuredPose'
          description: The poses measured so far, in the order of `tensions`.
        reason:
          type:
          - string
          - 'null'
          description: Why it ended, when it did not complete.
        result:
          oneOf:
          - $ref: '#/components/schemas/CalibrateResponse'
            description: |-
              The fit of the poses at rest (`POST /v1/calibrate`'s answer), once
              completed.
          - type: 'null'
        rig:
          type: string
          description: Rig id.
        state:
          $ref: '#/components/schemas/CalibrationState'
          description: Where it is.
        tensions:
          type: array
          items:
            type: array
            items:
              type: number
              format: double
          description: The tensions to apply, in order.
    CalibrationState:
      type: string
      description: Where a calibration run is.
      enum:
      - pending
      - measuring
      - fitting
      - completed
      - stopped
      - aborted
      - failed
    ClientHeartbeat:
      type: object
      description: Client `heartbeat`.
      required:
      - setpoint
      - state
      properties:
        applied:
          type: integer
          format: int64
          description: Frames applied in this session.
          minimum: 0
        dropped:
          type: integer
          format: int64
          description: Frames dropped in this session (out of order, duplicate, malformed).
          minimum: 0
        last_seq:
          type:
          - integer
          - 'null'
          format: int64
          description: Last server `seq` applied in this session.
          minimum: 0
        setpoint:
          type: array
          items:
            type: number
            format: double
          description: Set-point the sink holds [N].
        sink_errors:
          type: integer
          format: int64
          description: Sink writes that failed since the bridge started.
          minimum: 0
        state:
          $ref: '#/components/schemas/LinkState'
          description: Link state.
        telemetry:
          oneOf:
          - $ref: '#/components/schemas/Telemetry'
            description: What a simulated rig reports about itself.
          - type: 'null'
    ClientMessage:
      oneOf:
      - $ref: '#/components/schemas/ClientMessageHello'
      - $ref: '#/components/schemas/ClientMessageHeartbeat'
      description: Messages from the controller PC.
      discriminator:
        propertyName: type
        mapping:
          heartbeat: '#/components/schemas/ClientMessageHeartbeat'
          hello: '#/components/schemas/ClientMessageHello'
    ClientMessageHeartbeat:
      allOf:
      - $ref: '#/components/schemas/ClientHeartbeat'
      - type: object
        required:
        - type
        properties:
          type:
            type: string
            enum:
            - heartbeat
      description: Liveness and the rig's applied state.
    ClientMessageHello:
      allOf:
      - $ref: '#/components/schemas/Hello'
      - type: object
        required:
        - type
        properties:
          type:
            type: string
            enum:
            - hello
      description: First message of a session.
    CommandReport:
      type: object
      description: |-
        A time-varying tension command: `tension[k]` at `t[k]`, linear in time
        between instants, then `terminal` from the last instant (`T`) on.
      required:
      - t
      - tension
      - hold
      - terminal
      - residual
      properties:
        hold:
          type: string
          description: 'How the command runs between instants: `linear`.'
        residual:
          type: array
          items:
            type: number
            format: double
          description: '`‖W(θd(t_k)) α_k − τ_d(t_k)‖` at each instant [N m].'
        t:
          type: array
          items:
            type: number
            format: double
          description: Command instants `t_k = k·command_dt`, the last exactly `T` [s].
        tension:
          type: array
          items:
            type: array
            items:
              type: number
              format: double
          description: '`α_k` at each instant, m1..m6 [N].'
        terminal:
          type: array
          items:
            type: number
            format: double
          description: The constant tension from `T` on [N].
    DesiredReport:
      type: object
      description: The desired path samples (Eq. 23) and torques (Eq. 26).
      required:
      - t
      - points
      - joint
      - torques
      - achieved_torques
      properties:
        achieved_torques:
          type: array
          items:
            type: array
            items:
              type: number
              format: double
          description: '`W(θ_i) v` [N m].'
        joint:
          type: array
          items:
            type: array
            items:
              type: number
              format: double
          description: '`θ_d(t_i)` [rad].'
        points:
          type: array
          items:
            type: array
            items:
              type: number
              format: double
          description: '`x_i` [m].'
        t:
          type: array
          items:
            type: number
            format: double
          description: '`t_i = iT/n` [s].'
        torques:
          type: array
          items:
            type: array
            items:
              type: number
              format: double
          description: '`τ_d(x_i)` [N m].'
    Elbow:
      type: string
      description: Elbow branch of the inverse kinematics.
      enum:
      - positive
      - negative
    EndPoints:
      type: object
      description: |-
        Each method's end point at the end of the simulation on one plant [m]
        (the last sample of `simulation.x` of the replayed plan; its distance to
        the goal is `final_error`). Where the rest point is, not only how far: a
        drift that always points the same way is a bias to correct, a scatter
        is not.
      properties:
        conventional:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: The conventional method's (absent if it failed or was not run).
        shaped:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: The shaped method's.
        tracking:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: The tracking method's.
    ErrorBody:
      type: object
      description: Error body of every failed request.
      required:
      - error
      properties:
        error:
          $ref: '#/components/schemas/ErrorDetail'
          description: The error.
      example:
        error:
          code: unreachable
          field: goal
          message: point [0.9, 0] is at distance 0.9000 m from the shoulder; reachable (non-singular) distances are 0.0820..0.5480 m
    ErrorCode:
      type: string
      description: |-
        Machine-readable error class, one snake_case string on the wire. Codes
        are added, never renamed; a client that meets a code it does not know
        can still act on the HTTP status.
      enum:
      - invalid_json
      - invalid_request
      - bad_request
      - out_of_range
      - not_finite
      - unreachable
      - singular
      - invalid_arrangement
      - infeasible
      - solver_failed
      - simulation_failed
      - not_implemented
      - payload_too_large
      - unsupported_media_type
      - not_found
      - method_not_allowed
      - request_timeout
      - overloaded
      - timeout
      - internal
      - bridge_disabled
      - unauthorized
      - forbidden
      - too_many_sessions
      - too_many_rigs
      - rig_connected
      - rig_not_connected
      - rig_busy
      - estop_latched
      - invalid_rig
      - upgrade_required
    ErrorDetail:
      type: object
      description: Machine-readable error.
      required:
      - code
      - message
      properties:
        code:
          $ref: '#/components/schemas/ErrorCode'
          description: |-
            Error class: `invalid_json`, `out_of_range`, `not_finite`, `unreachable`,
            `singular`, `invalid_arrangement`, `infeasible`, `solver_failed`, ...
        field:
          type:
          - string
          - 'null'
          description: The request field at fault (`goal`, `arm.muscles[2]`, ...), if any.
        message:
          type: string
          description: Human-readable reason.
    EstopNotice:
      type: object
      description: '`estop`.'
      required:
      - reason
      properties:
        reason:
          type: string
          description: Who or what pulled it.
    EstopResponse:
      type: object
      description: '`POST /v1/bridge/estop`.'
      required:
      - estop
      - rigs
      - aborted
      properties:
        aborted:
          type: array
          items:
            type: integer
            format: int64
            minimum: 0
          description: Executions aborted.
        estop:
          type: boolean
          description: Whether the e-stop is latched now.
        rigs:
          type: array
          items:
            type: string
          description: Rigs told to go to their safe set-point.
    ExecutionCommand:
      type: object
      description: |-
        A tension command that varies in time, as a tracking plan response's
        `command` carries it: `tension[k]` at `t[k]`, linear in time between
        instants, then `terminal` from the last instant `T` on (a step at `T`).
      required:
      - t
      - tension
      - terminal
      properties:
        hold:
          $ref: '#/components/schemas/Interpolation'
          description: 'How the command runs between instants: `linear`.'
        residual:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: |-
            The planner's torque residual at each instant [N m], as a plan
            response reports it: optional, one per instant; journalled with the
            request, not streamed.
        t:
          type: array
          items:
            type: number
            format: double
          description: |-
            Command instants [s]: `t[0] = 0`, strictly increasing; the last is
            the command's duration `T`, at most 60 s.
        tension:
          type: array
          items:
            type: array
            items:
              type: number
              format: double
          description: |-
            The tension at each instant, m1..m6 [N]: one per instant, within the
            rig's limits.
        terminal:
          type: array
          items:
            type: number
            format: double
          description: The tension held from `T` on [N], within the rig's limits.
      additionalProperties: false
      example:
        hold: linear
        t:
        - 0.0
        - 0.5
        - 1.0
        tension:
        - - 0.0
          - 10.0
          - 40.0
          - 0.0
          - 20.0
          - 30.0
        - - 0.0
          - 30.0
          - 60.0
          - 0.0
          - 25.0
          - 35.0
        - - 0.0
          - 20.0
          - 50.0
          - 0.0
          - 30.0
          - 40.0
        terminal:
        - 0.0
        - 20.0
        - 50.0
        - 0.0
        - 30.0
        - 40.0
    ExecutionList:
      type: object
      description: '`GET /v1/executions`.'
      required:
      - executions
      properties:
        executions:
          type: array
          items:
            $ref: '#/components/schemas/ExecutionStatus'
          description: Executions, newest first.
    ExecutionNotice:
      type: object
      description: '`execution`: a state change of an execution on this rig.'
      required:
      - id
      - state
      properties:
        id:
          type: integer
          format: int64
          description: Execution id.
          minimum: 0
        reason:
          type:
          - string
          - 'null'
          description: Why it ended, for terminal states.
        state:
          $ref: '#/components/schemas/ExecutionState'
          description: New state.
    ExecutionRequest:
      type: object
      description: |-
        `POST /v1/executions`: run a tension command on a rig.

        Give exactly one of `tension` (e.g. a plan response's `tension`), `plan`
        (a plan request, planned first) or `command` (a tracking plan
        response's `command`). The set-points ramp from the rig's current
        set-point to the target (a command's first value) over `ramp` seconds
        (lengthened if needed so that no muscle changes faster than the slew
        limit). A constant target is then held for `hold` seconds; a command
        (given, or planned by a `"method": "tracking"` plan) is streamed
        resampled at `rate_hz`, then its `terminal` is held for `hold` seconds.
        The set-points finally release back to the rig's safe set-point over
        `release` seconds. A command the rig cannot follow as given (a value
        outside its limits, a change faster than its slew limit) is refused,
        never clamped or smoothed.
      required:
      - rig
      properties:
        command:
          oneOf:
          - $ref: '#/components/schemas/ExecutionCommand'
            description: |-
              A time-varying command to stream (a tracking plan response's
              `command`, as it is).
          - type: 'null'
        hold:
          type: number
          format: double
          description: |-
            How long the target, or a command's `terminal` after the command,
            is held [s].
          default: 5.0
          maximum: 3600
          minimum: 0
        plan:
          oneOf:
          - $ref: '#/components/schemas/PlanRequest'
            description: |-
              A plan request whose `tension` is the target, or, for `"method":
              "tracking"`, whose `command` is streamed.
          - type: 'null'
        ramp:
          type: number
          format: double
          description: Shortest ramp duration [s].
          default: 1.0
          maximum: 60
          minimum: 0
        rate_hz:
          type: number
          format: double
          description: Set-point rate [Hz], at most 1000.
          default: 500.0
          maximum: 1000
          minimum: 1
        release:
          type:
          - number
          - 'null'
          format: double
          description: Shortest release duration [s]; omitted → `ramp`.
          maximum: 60
          minimum: 0
        rig:
          type: string
          description: Rig id (its controller PC must be connected).
        slew:
          type:
          - number
          - 'null'
          format: double
          description: Narrows the rig's slew limit [N/s] (never widens it).
        tension:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: Target tension m1..m6 [N]; must lie within the limits.
        v_max:
          oneOf:
          - $ref: '#/components/schemas/Bound'
            description: Narrows the rig's upper limit [N] (never widens it).
          - type: 'null'
        v_min:
          oneOf:
          - $ref: '#/components/schemas/Bound'
            description: Narrows the rig's lower limit [N] (never widens it).
          - type: 'null'
      additionalProperties: false
      example:
        hold: 8.0
        ramp: 1.0
        rate_hz: 500
        rig: lab-arm-1
        tension:
        - 0.0
        - 41.2
        - 73.5
        - 0.0
        - 12.9
        - 0.0
    ExecutionState:
      type: string
      description: Life cycle of an execution.
      enum:
      - pending
      - running
      - completed
      - stopped
      - aborted
    ExecutionStatus:
      type: object
      description: State and record of one execution.
      required:
      - id
      - rig
      - state
      - created
      - frames_sent
      - target
      - limits
      - rate_hz
      - ramp
      - hold
      - release
      properties:
        command_duration:
          type:
          - number
          - 'null'
          format: double
          description: |-
            A command's effective duration [s], streamed after the ramp (its
            `T`, shortened by a stop); absent for a constant target.
        created:
          type: number
          format: double
          description: When it was accepted [Unix s].
        ended:
          type:
          - number
          - 'null'
          format: double
          description: When it ended [Unix s].
        first_seq:
          type:
          - integer
          - 'null'
          format: int64
          description: Session `seq` of the first frame.
          minimum: 0
        frames_sent:
          type: integer
          format: int64
          description: Frames sent so far.
          minimum: 0
        hold:
          type: number
          format: double
          description: Hold duration [s] (after the command, if any).
        id:
          type: integer
          format: int64
          description: Execution id.
          minimum: 0
        last_seq:
          type:
          - integer
          - 'null'
          format: int64
          description: Session `seq` of the last frame.
          minimum: 0
        last_setpoint:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: Last set-point sent [N].
        limits:
          $ref: '#/components/schemas/RigLimits'
          description: Effective limits.
        phase:
          oneOf:
          - $ref: '#/components/schemas/Phase'
            description: Phase of the last frame.
          - type: 'null'
        ramp:
          type: number
          format: double
          description: Effective ramp duration [s] (≥ the requested one).
        rate_hz:
          type: number
          format: double
          description: Set-point rate [Hz].
        reason:
          type:
          - string
          - 'null'
          description: Why it ended (or `null` while it runs / if it completed).
        release:
          type: number
          format: double
          description: Effective release duration [s].
        rig:
          type: string
          description: Rig id.
        start_setpoint:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: Set-point the ramp started from [N].
        started:
          type:
          - number
          - 'null'
          format: double
          description: When its first frame was sent [Unix s].
        state:
          $ref: '#/components/schemas/ExecutionState'
          description: Life-cycle state.
        target:
          type: array
          items:
            type: number
            format: double
          description: 'Target tension [N]: the constant one, or a command''s `terminal`.'
        timing:
          oneOf:
          - $ref: '#/components/schemas/TimingStats'
            description: Send-side timing, once frames flowed.
          - type: 'null'
    ExperimentRequest:
      type: object
      description: |-
        An experiment design: which tensions to apply so that their rest poses
        determine the arrangement best.
      required:
      - count
      - v_min
      - v_max
      properties:
        arm:
          oneOf:
          - $ref: '#/components/schemas/ArmSpec'
            description: |-
              The nominal arm the rest poses are predicted on; omitted → the
              default arm.
          - type: 'null'
        candidates:
          type: integer
          format: int32
          description: Random candidates to choose from, `count` to 20,000.
          default: 2000
          maximum: 20000
          minimum: 0
        count:
          type: integer
          format: int32
          description: Tensions to choose, 10 to 200.
          maximum: 200
          minimum: 10
        min_stiffness:
          type: number
          format: double
          description: |-
            Least stiffness of every rest pose, `λ_min(K)` [N m/rad], so that it
            stays a stable rest pose on a rig that differs from the model.
          default: 0.5
          maximum: 1000
          minimum: 0
        noise:
          oneOf:
          - $ref: '#/components/schemas/NoiseSpec'
            description: |-
              The noise the poses will be measured with: exactly one of `joints`
              and `point`; omitted → `{"joints": 0.0017453292519943296}` (0.1°).
          - type: 'null'
        prior_sigma:
          type: number
          format: double
          description: σ of the prior on every attachment coordinate [m], in [1e-6, 0.1].
          default: 0.002
          maximum: 0.1
          minimum: 1e-6
        region:
          oneOf:
          - $ref: '#/components/schemas/RegionSpec'
            description: |-
              Task-space box the rest poses must lie in; omitted → the paper's
              workspace, x in [−0.35, 0.2], y in [0.15, 0.45].
          - type: 'null'
        seed:
          type: integer
          format: int64
          description: Seed of the candidate generator (SplitMix64, docs/model.md §20).
          minimum: 0
        v_max:
          $ref: '#/components/schemas/Bound'
          description: 'Upper bound on every tension [N]: one number or six.'
        v_min:
          $ref: '#/components/schemas/Bound'
          description: 'Lower bound on every tension [N]: one number or six.'
      additionalProperties: false
      example:
        count: 24
        seed: 1
        v_max: 300.0
        v_min: 10.0
    ExperimentResponse:
      type: object
      description: The chosen tensions, most informative first.
      required:
      - tensions
      - rest_poses
      - predicted_std
      - candidates
      properties:
        candidates:
          type: integer
          format: int32
          description: |-
            Valid candidates (reachable, stable, within the bounds) the tensions
            were chosen from.
          minimum: 0
        predicted_std:
          type: array
          items:
            $ref: '#/components/schemas/AttachmentStd'
          description: |-
            Posterior σ of each attachment coordinate a fit of these rest poses
            would have [m], at the request's noise and prior.
        rest_poses:
          type: array
          items:
            $ref: '#/components/schemas/RestPose'
          description: Where each comes to rest on the nominal arm.
        tensions:
          type: array
          items:
            type: array
            items:
              type: number
              format: double
          description: |-
            The tensions to apply, m1..m6 [N], in the order chosen (each adds the
            most information to those before it).
    FailedSample:
      type: object
      description: A plant the study could not simulate.
      required:
      - sample
      - code
      - reason
      properties:
        code:
          type: string
          description: The planner's error code (`out_of_range`, `simulation_failed`, …).
        reason:
          type: string
          description: Its message, with the field.
        sample:
          type: integer
          format: int32
          description: Index of the plant in draw order (0-based).
          minimum: 0
    FitSpec:
      type: object
      description: Which parameters to fit.
      properties:
        attachments:
          type: boolean
          description: The 24 attachment coordinates (must be `true`).
          default: true
        links:
          type: boolean
          description: |-
            The link lengths: not supported (they are held at `arm.links`;
            `true` is refused).
          default: false
      additionalProperties: false
    FitStatus:
      type: string
      description: How a fit ended.
      enum:
      - converged
      - max_iterations
      - collapsed
      - far_from_prior
    Frame:
      type: object
      description: One tension set-point streamed by the server.
      required:
      - seq
      - t
      - tension
      - phase
      properties:
        phase:
          $ref: '#/components/schemas/Phase'
          description: Phase of the execution.
        seq:
          type: integer
          format: int64
          description: 'Sequence number: +1 per frame within a session, from 1.'
          minimum: 0
        t:
          type: number
          format: double
          description: Execution time of this set-point [s] (0 at the first frame).
        tension:
          type: array
          items:
            type: number
            format: double
          description: Tension m1..m6 [N], within the rig's limits.
      example:
        phase: ramp
        seq: 17
        t: 0.034
        tension:
        - 0.0
        - 12.5
        - 3.1
        - 0.0
        - 7.2
        - 4.4
    FrameSource:
      type: string
      description: Where a sink frame came from.
      enum:
      - server
      - watchdog
      - estop
      - link_lost
      - shutdown
      - startup
    GridSpec:
      type: object
      description: A task-space grid for the potential field.
      required:
      - x
      - y
      - resolution
      properties:
        resolution:
          type: array
          items:
            type: integer
            format: int32
            minimum: 2
          description: '`[nx, ny]` points, each at least 2; `nx·ny` ≤ 1 000 000.'
          maxItems: 2
          minItems: 2
        x:
          type: array
          items:
            type: number
            format: double
          description: '`[x_min, x_max]` [m].'
          maxItems: 2
          minItems: 2
        y:
          type: array
          items:
            type: number
            format: double
          description: '`[y_min, y_max]` [m].'
          maxItems: 2
          minItems: 2
      additionalProperties: false
    Health:
      type: object
      description: Liveness.
      required:
      - status
      - version
      properties:
        status:
          type: string
          description: Always `ok`.
        version:
          type: string
          description: Server version.
    Hello:
      type: object
      description: '`hello`: who the rig is and what it accepts.'
      required:
      - protocol
      - limits
      - setpoint
      - watchdog_ms
      - sink
      properties:
        agent:
          type: string
          description: Client software and version, for display.
        limits:
          $ref: '#/components/schemas/RigLimits'
          description: The rig's limits.
        protocol:
          type: integer
          format: int32
          description: '[`PROTOCOL_VERSION`] the client speaks.'
          minimum: 0
        setpoint:
          type: array
          items:
            type: number
            format: double
          description: The set-point the rig holds now [N]; the next ramp starts here.
        sink:
          type: string
          description: Kind of sink (`udp`, `serial`, `ros2`, `stdout`, `sim`), for display.
        watchdog_ms:
          type: integer
          format: int64
          description: |-
            The client's watchdog timeout [ms]: the server refuses rates that
            would not feed it at least twice per timeout.
          minimum: 0
    IntegratorKind:
      type: string
      description: ODE integrator.
      enum:
      - dp45
      - rk4
    Interpolation:
      type: string
      description: How a command runs between its instants.
      enum:
      - linear
    LaneStats:
      type: object
      description: Occupancy of both lanes, as `/readyz` reports it.
      required:
      - small
      - study
      properties:
        small:
          $ref: '#/components/schemas/PoolStats'
          description: The small lane (plans, figures of one plan, coarse grids).
        study:
          $ref: '#/components/schemas/PoolStats'
          description: |-
            The study lane (studies, batches, experiments, calibrations, long
            simulations, dense grids).
    LeastTension:
      type: string
      description: |-
        What the least-tension stage (the tension of least norm within the cap
        `f*·(1 + 1e-3) + 1e-6` N·m of the Eq. (17) optimum `f*`) did with a
        shaped plan's first-stage answer.
      enum:
      - applied
      - not_needed
      - skipped
    LeastTensionSkip:
      type: string
      description: Why the least-tension stage was skipped.
      enum:
      - disabled
      - first_stage_not_optimal
      - solver_failed
      - rejected
    LinkSpec:
      type: object
      description: One link (Table 1).
      required:
      - mass
      - length
      - com
      - inertia
      - viscosity
      properties:
        com:
          type: number
          format: double
          description: Distance of the centre of gravity from the proximal joint [m].
        inertia:
          type: number
          format: double
          description: Moment of inertia about the centre of gravity [kg m²].
        length:
          type: number
          format: double
          description: Length [m].
        mass:
          type: number
          format: double
          description: Mass [kg].
        viscosity:
          type: number
          format: double
          description: Joint viscosity [N m s/rad].
      additionalProperties: false
    LinkState:
      type: string
      description: State of the link as the client sees it.
      enum:
      - idle
      - streaming
      - watchdog
      - estop
    MeasuredPose:
      type: object
      description: One pose as the rig reported it under one tension.
      required:
      - tension
      - execution
      - joints
      - point
      - samples
      - at_rest
      - settle_time
      properties:
        at_rest:
          type: boolean
          description: |-
            Whether the rig was at rest; a pose taken when `settle` ran out is
            not, and is left out of the fit.
        execution:
          type: integer
          format: int64
          description: The execution that held it (its frames are in the journal).
          minimum: 0
        joints:
          type: array
          items:
            type: number
            format: double
          description: Mean of the readings' joint angles [rad].
        point:
          type: array
          items:
            type: number
            format: double
          description: Mean of the readings' end points [m].
        samples:
          type: integer
          format: int32
          description: Readings averaged.
          minimum: 0
        settle_time:
          type: number
          format: double
          description: Time from reaching the tension to the first averaged reading [s].
        tension:
          type: array
          items:
            type: number
            format: double
          description: The tension applied [N].
    Measurement:
      type: object
      description: |-
        One rest pose: the constant tension applied and the pose measured at
        rest, as joint angles or as the end point (exactly one of the two).
      required:
      - tension
      properties:
        joints:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: Measured joint angles `[θ1, θ2]` [rad].
          maxItems: 2
          minItems: 2
        point:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: |-
            Measured end point `[x, y]` [m], converted to joints by the inverse
            kinematics of `arm` on its elbow branch.
          maxItems: 2
          minItems: 2
        tension:
          type: array
          items:
            type: number
            format: double
          description: The tension applied, m1..m6 [N], each in [0, 1e6].
          maxItems: 6
          minItems: 6
      additionalProperties: false
    Method:
      type: string
      description: Planning method.
      enum:
      - shaped
      - conventional
      - tracking
    MethodStudies:
      type: object
      description: Per-method studies; a method not asked for is absent.
      properties:
        conventional:
          oneOf:
          - $ref: '#/components/schemas/MethodStudy'
            description: The conventional method.
          - type: 'null'
        shaped:
          oneOf:
          - $ref: '#/components/schemas/MethodStudy'
            description: The shaped method.
          - type: 'null'
        tracking:
          oneOf:
          - $ref: '#/components/schemas/MethodStudy'
            description: The tracking method (its command, ending on its terminal tension).
          - type: 'null'
    MethodStudy:
      type: object
      description: What one method's constant tension does over the random plants.
      required:
      - tension
      - simulated
      - convergence_rate
      - settled
      - failed
      properties:
        convergence_rate:
          type: number
          format: double
          description: Fraction of the simulated plants that converged (`metrics.converged`).
        drift_per_mm:
          type:
          - number
          - 'null'
          format: double
          description: |-
            The linearised prediction on `arm`: RMS end-point drift of the rest
            point per mm of attachment error (`sensitivity.drift_per_mm` of the
            nominal plan) [m per mm].
        failed:
          type: array
          items:
            $ref: '#/components/schemas/FailedSample'
          description: |-
            Plants that could not be simulated (an invalid draw, a start the
            plant cannot reach, a simulation that failed), each with why.
        final_error:
          oneOf:
          - $ref: '#/components/schemas/Percentiles'
            description: '`final_error` over the simulated plants [m]; `null` if none was.'
          - type: 'null'
        final_error_rms_per_mm:
          type:
          - number
          - 'null'
          format: double
          description: |-
            The Monte Carlo counterpart: RMS over the simulated plants of the
            final error, divided by `perturbation.attachment` in mm [m per mm];
            `null` without attachment error.
        max_deviation:
          oneOf:
          - $ref: '#/components/schemas/Percentiles'
            description: '`max_deviation` [m].'
          - type: 'null'
        rms_path_error:
          oneOf:
          - $ref: '#/components/schemas/Percentiles'
            description: '`rms_path_error` [m].'
          - type: 'null'
        settled:
          type: integer
          format: int32
          description: Plants that settled within the horizon.
          minimum: 0
        settling_time:
          oneOf:
          - $ref: '#/components/schemas/Percentiles'
            description: '`settling_time` over the plants that settled [s].'
          - type: 'null'
        simulated:
          type: integer
          format: int32
          description: |-
            Plants simulated: `samples` less the `failed` ones. Every statistic
            below is over these.
          minimum: 0
        tension:
          type: array
          items:
            type: number
            format: double
          description: The tension planned on `arm` and run on every plant [N].
    Metrics:
      type: object
      description: Path metrics (docs/model.md §15).
      required:
      - final_error
      - max_deviation
      - rms_path_error
      - peak_speed
      - final_speed
      - converged
      properties:
        converged:
          type: boolean
          description: |-
            Whether it settled, ended within 1 mm of the goal and at rest there
            (`final_speed` ≤ 1 mm/s). All metrics are measured on a grid of at
            most 2 ms, whatever the output step `dt`.
        final_error:
          type: number
          format: double
          description: '`|x(end) − xf|` [m].'
        final_speed:
          type: number
          format: double
          description: End-point speed at the end of the run [m/s].
        max_deviation:
          type: number
          format: double
          description: Largest distance from the straight segment `x0 → xf` [m].
        max_torque_residual:
          type:
          - number
          - 'null'
          format: double
          description: |-
            Tracking only: the largest `‖W(θd(t_k)) α_k − τ_d(t_k)‖` over the
            command instants [N m].
        peak_speed:
          type: number
          format: double
          description: Peak end-point speed [m/s].
        rms_path_error:
          type: number
          format: double
          description: RMS distance to the desired path [m].
        saturated_fraction:
          type:
          - number
          - 'null'
          format: double
          description: |-
            Tracking only: the fraction of instants with some tension at a bound
            and a torque residual above 1e-6 N m (the bounds cannot give the
            computed torque there).
        settling_time:
          type:
          - number
          - 'null'
          format: double
          description: 5% settling time [s]; `null` if it never settles within the horizon.
    MuscleSpec:
      type: object
      description: One straight-line muscle.
      required:
      - name
      - origin
      - insertion
      properties:
        insertion:
          $ref: '#/components/schemas/AttachmentSpec'
          description: Distal attachment.
        name:
          type: string
          description: Display name (`m1`..`m6`).
        origin:
          $ref: '#/components/schemas/AttachmentSpec'
          description: Proximal attachment.
      additionalProperties: false
    NoiseSpec:
      type: object
      description: |-
        Measurement noise: independent Gaussian errors of each measured joint
        angle or end-point coordinate.
      properties:
        joints:
          type:
          - number
          - 'null'
          format: double
          description: σ of each measured joint angle [rad], in [1e-7, 0.1].
          maximum: 0.1
          minimum: 1e-7
        point:
          type:
          - number
          - 'null'
          format: double
          description: σ of each measured end-point coordinate [m], in [1e-7, 0.05].
          maximum: 0.05
          minimum: 1e-7
      additionalProperties: false
    Observability:
      type: object
      description: Observability of the attachment coordinates by the measurements alone.
      required:
      - singular_values
      - unobserved
      properties:
        singular_values:
          type: array
          items:
            type: number
            format: double
          description: |-
            Singular values of the noise-whitened Jacobian of the measurements
            without the prior, descending (24; dimensionless per metre, [1/m]).
        unobserved:
          type: array
          items:
            type: string
          description: |-
            Coordinates the measurements leave effectively undetermined
            (posterior σ > 0.9 × `prior_sigma`), named `m3.origin.x` (muscle
            m1..m6 in `arm.muscles` order, `x` = along, `y` = perpendicular).
    OptimizerReport:
      type: object
      description: What the optimiser did.
      required:
      - solver
      - objective
      - status
      - iterations
      - max_violation
      - solve_seconds
      properties:
        backend:
          oneOf:
          - $ref: '#/components/schemas/Backend'
            description: |-
              Which implementation produced the answer: `dense_ipm` (the SOCP's
              specialised interior point, accepted only with a certified gap),
              `clarabel` (the SOCP's general fallback: equal bounds, infeasible
              boxes, anything the fast path cannot certify) or `nelder_mead`;
              absent for the conventional method.
          - type: 'null'
        evaluations:
          type: integer
          format: int32
          description: Objective evaluations (Nelder–Mead).
          minimum: 0
        first_stage_objective:
          type:
          - number
          - 'null'
          format: double
          description: |-
            The Eq. (17) optimum before the least-tension stage [N m]; `objective`
            is the returned tension's value, at most `first_stage_objective ·
            (1 + 1e-3) + 1e-6`. Absent for the conventional method.
        gap:
          type:
          - number
          - 'null'
          format: double
          description: |-
            Certified duality gap of the first stage, i.e. of
            `first_stage_objective` (SOCP).
        iterations:
          type: integer
          format: int32
          description: Solver iterations.
          minimum: 0
        least_tension:
          oneOf:
          - $ref: '#/components/schemas/LeastTension'
            description: |-
              What the least-tension stage did: `applied` (the tension returned is
              the least one within the cap), `not_needed` (the first stage's
              tension was already the least) or `skipped` (the first stage's
              tension is returned untested; `least_tension_skipped` says why).
              Absent for the conventional method.
          - type: 'null'
        least_tension_skipped:
          oneOf:
          - $ref: '#/components/schemas/LeastTensionSkip'
            description: Why the least-tension stage was skipped; present only then.
          - type: 'null'
        max_violation:
          type: number
          format: double
          description: Largest violation of `v_min ≤ v ≤ v_max` [N].
        objective:
          type: number
          format: double
          description: |-
            `f(k_e)` of Eq. (17) at the answer [N m]: the value of the returned
            tension, after the least-tension stage.
        solve_seconds:
          type: number
          format: double
          description: Wall time of the solve [s].
        solver:
          type: string
          description: '`socp`, `nelder_mead` or `none`.'
        status:
          type: string
          description: Solver status (`optimal`, ...; `given` for the conventional method).
    Outlier:
      type: object
      description: A measurement the fit left out as an outlier.
      required:
      - index
      - residual
      - reason
      properties:
        index:
          type: integer
          format: int32
          description: Index in `measurements` (0-based).
          minimum: 0
        reason:
          type: string
          description: 'Why it is an outlier: the residual and the threshold it exceeds.'
        residual:
          type: number
          format: double
          description: |-
            Its noise-whitened residual on the fitted model, `‖K⁻¹ W v‖ / σ`
            (about the rest-pose error in σ of the declared noise).
    PathShape:
      type: string
      description: The time profile of the desired straight-line path.
      enum:
      - cubic
      - quintic
    Percentiles:
      type: object
      description: Nearest-rank percentiles of a metric over the plants.
      required:
      - p50
      - p90
      - p99
      - max
      properties:
        max:
          type: number
          format: double
          description: Largest value.
        p50:
          type: number
          format: double
          description: Median.
        p90:
          type: number
          format: double
          description: 90th percentile.
        p99:
          type: number
          format: double
          description: 99th percentile.
    PerturbationSpec:
      type: object
      description: |-
        Gaussian errors of a plant against the model, each parameter independent,
        each σ bounded so that a plant stays a physical arm (docs/model.md §20,
        "Bounds on σ").
      properties:
        attachment:
          type: number
          format: double
          description: |-
            σ of each of the 24 attachment coordinates [m] (default 0.001), at
            most 5 % of `arm`'s shortest link (0.0117 m on the default arm).
          default: 0.001
          minimum: 0
        inertia:
          type: number
          format: double
          description: σ of each link inertia, relative (default 0), at most 0.25.
          default: 0.0
          maximum: 0.25
          minimum: 0
        length:
          type: number
          format: double
          description: |-
            σ of each link length [m] (default 0), at most 5 % of `arm`'s
            shortest link; the centre of gravity keeps its fraction of the
            length.
          default: 0.0
          minimum: 0
        mass:
          type: number
          format: double
          description: σ of each link mass, relative (0.1 = 10 %; default 0), at most 0.25.
          default: 0.0
          maximum: 0.25
          minimum: 0
        viscosity:
          type: number
          format: double
          description: σ of each joint viscosity, relative (default 0), at most 0.25.
          default: 0.0
          maximum: 0.25
          minimum: 0
      additionalProperties: false
    Phase:
      type: string
      description: Phase of an execution a set-point belongs to.
      enum:
      - ramp
      - hold
      - release
      - safe
    PlanRequest:
      type: object
      description: 'A planning request: the arm, start and goal, and the paper''s parameters.'
      required:
      - start
      - goal
      properties:
        arm:
          oneOf:
          - $ref: '#/components/schemas/ArmSpec'
            description: |-
              Arm and muscle arrangement; omitted → the paper's arm (Table 1) and
              the default arrangement (docs/model.md §6).
          - type: 'null'
        arrival_time:
          type: number
          format: double
          description: Arrival time `T` of the desired cubic path, Eq. (22) [s].
          default: 0.5
          maximum: 60
          minimum: 0.001
        command_dt:
          type:
          - number
          - 'null'
          format: double
          description: |-
            Tracking only: the spacing of the command instants [s], in
            [0.001, 0.1] and at most `arrival_time / 2`; `T` is divided into
            whole steps, the last ending exactly at `T`. Default 0.01.
          maximum: 0.1
          minimum: 0.001
        goal:
          type: array
          items:
            type: number
            format: double
          description: Desired end-point position `xf` [m].
          maxItems: 2
          minItems: 2
        k_e:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: Arbitrary vector `k_e` for the conventional method; default `50·1` (Eq. 28).
          maxItems: 6
          minItems: 6
        max_sensitivity:
          oneOf:
          - $ref: '#/components/schemas/SensitivityBound'
            description: |-
              Shaped method: a bound on the *certified* drift of the goal's rest
              point per mm of attachment error (`sensitivity.certified_per_mm`, an
              upper bound of `sensitivity.drift_per_mm`), kept by the optimiser as
              second-order cones (docs/model.md §21). Omitted → no bound.
          - type: 'null'
        method:
          $ref: '#/components/schemas/Method'
          description: |-
            `shaped` (the paper's proposed method), `conventional` (PTP, Eq. 28)
            or `tracking` (a time-varying tension that follows the desired path,
            then the constant `terminal` tension; docs/model.md §22).
        min_stiffness:
          type:
          - number
          - 'null'
          format: double
          description: |-
            Shaped method: least stiffness of the goal, `λ_min(∇²P(θd)) ≥
            min_stiffness` [N m/rad], so that the optimised tension keeps the goal
            a stable equilibrium (a convex constraint the paper does not state;
            see docs/paper-scenarios.md, goal E). `null` → the paper's problem
            exactly, which may return an unstable goal (`stability.stable`).
          default: 0.5
          maximum: 1000
          minimum: 0
        path:
          $ref: '#/components/schemas/PathShape'
          description: |-
            The desired path's time profile: the paper's `cubic` (Eq. 22) or the
            minimum-jerk `quintic`; used for the samples, the computed torques
            and `rms_path_error`, by every method.
        plant:
          oneOf:
          - $ref: '#/components/schemas/ArmSpec'
            description: |-
              The arm the simulation runs on, when it differs from the planning
              model `arm` (e.g. the rig as measured, or `arm` with attachment
              errors): the plan (tension, desired path, stability) is computed on
              `arm`, `simulation` and `metrics` come from running that tension on
              `plant`, and `plant_equilibrium` reports where it really settles.
              Same schema and defaults as `arm`; its `elbow`, if given, must equal
              `arm`'s. Omitted → `arm` (docs/model.md §19).
          - type: 'null'
        potential:
          oneOf:
          - $ref: '#/components/schemas/GridSpec'
            description: Task-space potential grid; omitted → none.
          - type: 'null'
        robustness:
          oneOf:
          - $ref: '#/components/schemas/RobustnessSpec'
            description: |-
              The Monte Carlo study of `POST /v1/robustness` (read by that route
              only; a plan refuses it rather than ignore it).
          - type: 'null'
        samples:
          type: integer
          format: int32
          description: Number `n` of end-point samples on the desired path, Eq. (23).
          default: 4
          maximum: 1000
          minimum: 1
        simulate:
          oneOf:
          - $ref: '#/components/schemas/Simulate'
            description: 'Forward simulation: omitted → defaults (5 s, 1 ms), `false` → none.'
          - type: 'null'
        solver:
          $ref: '#/components/schemas/Solver'
          description: Solver for the shaped method.
        start:
          type: array
          items:
            type: number
            format: double
          description: Initial end-point position `x0` [m].
          maxItems: 2
          minItems: 2
        terminal:
          oneOf:
          - $ref: '#/components/schemas/Terminal'
            description: |-
              Tracking only: the constant tension held from `T` on (default
              `"shaped"`, the shaped optimum of the same request; `"conventional"`,
              `N(θd)·50·1`; or six numbers, a `k_e` whose `N(θd) k_e` must lie in
              the bounds).
          - type: 'null'
        v_max:
          $ref: '#/components/schemas/Bound'
          description: 'Upper bound on each internal force, Eq. (20) [N]: one number or six.'
        v_min:
          $ref: '#/components/schemas/Bound'
          description: 'Lower bound (pretension) on each internal force [N]: one number or six.'
      additionalProperties: false
      example:
        arrival_time: 0.5
        goal:
        - -0.2
        - 0.2
        samples: 4
        simulate:
          dt: 0.01
          duration: 3.0
        start:
        - 0.2
        - 0.4
        v_max: 500.0
    PlanResponse:
      type: object
      description: The planner's answer.
      required:
      - method
      - k_e
      - tension
      - goal_joint
      - start_joint
      - optimizer
      - desired
      - stability
      - sensitivity
      properties:
        command:
          oneOf:
          - $ref: '#/components/schemas/CommandReport'
            description: |-
              Tracking only: the time-varying command; `tension` is its terminal
              tension.
          - type: 'null'
        desired:
          $ref: '#/components/schemas/DesiredReport'
          description: The desired path samples and their torques.
        goal_joint:
          type: array
          items:
            type: number
            format: double
          description: '`θd` [rad].'
        k_e:
          type: array
          items:
            type: number
            format: double
          description: |-
            Minimum-norm arbitrary vector giving `tension` [N]: `N(θd) k_e = v`
            has many solutions, and this is the one equal to `v` itself. A
            conventional request's own `k_e` gives the same tension, so the two
            differ by a vector in the row space of `W(θd)`.
        method:
          $ref: '#/components/schemas/Method'
          description: The method used.
        metrics:
          oneOf:
          - $ref: '#/components/schemas/Metrics'
            description: Path metrics, with the simulation.
          - type: 'null'
        optimizer:
          $ref: '#/components/schemas/OptimizerReport'
          description: Optimiser report.
        plant_equilibrium:
          oneOf:
          - $ref: '#/components/schemas/PlantEquilibrium'
            description: |-
              With a `plant`: the rest point the tension settles at on the plant
              (Newton on `W_plant(θ) v = 0` from `θd`). Absent without a plant, or
              when Newton finds no rest point (docs/model.md §19).
          - type: 'null'
        potential:
          oneOf:
          - $ref: '#/components/schemas/PotentialGrid'
            description: Potential grid, if requested.
          - type: 'null'
        sensitivity:
          $ref: '#/components/schemas/Sensitivity'
          description: |-
            Linearised drift of the rest point per unit attachment error
            (docs/model.md §19).
        simulation:
          oneOf:
          - $ref: '#/components/schemas/SimulationReport'
            description: Simulated motion, if requested.
          - type: 'null'
        stability:
          $ref: '#/components/schemas/StabilityReport'
          description: Stability of the goal under `tension`.
        start_joint:
          type: array
          items:
            type: number
            format: double
          description: '`θ(0)` [rad].'
        tension:
          type: array
          items:
            type: number
            format: double
          description: Internal force `v = N(θd) k_e` = the constant tension command (Eqs. 5, 11) [N].
    PlantEquilibrium:
      type: object
      description: The rest point of the planned tension on the plant.
      required:
      - joint
      - point
      - stable
      properties:
        joint:
          type: array
          items:
            type: number
            format: double
          description: Joint angles `θ*` [rad] where `W_plant(θ*) v = 0`.
        point:
          type: array
          items:
            type: number
            format: double
          description: End point of `θ*` on the plant (forward kinematics) [m].
        stable:
          type: boolean
          description: |-
            Whether `θ*` is a strict minimum of the plant's potential (both
            eigenvalues of `K_plant(θ*)` positive).
    PoolStats:
      type: object
      description: A snapshot of the pool's occupancy.
      required:
      - workers
      - queue
      - busy
      - queued
      properties:
        busy:
          type: integer
          description: Worker permits held by computing jobs.
          minimum: 0
        queue:
          type: integer
          description: Queue slots behind the workers.
          minimum: 0
        queued:
          type: integer
          description: Jobs admitted and waiting for a worker.
          minimum: 0
        workers:
          type: integer
          description: Workers (jobs that may compute at once).
          minimum: 0
    PotentialGrid:
      type: object
      description: Task-space potential grid.
      required:
      - x
      - y
      - values
      properties:
        values:
          type: array
          items:
            type: array
            items:
              type:
              - number
              - 'null'
              format: double
          description: '`values[row][col]` = P at (x[col], y[row]) [J]; `null` if unreachable.'
        x:
          type: array
          items:
            type: number
            format: double
          description: Column coordinates [m].
        y:
          type: array
          items:
            type: number
            format: double
          description: Row coordinates [m].
    Readiness:
      type: object
      description: Readiness and the occupancy of both compute lanes.
      required:
      - status
      - lanes
      properties:
        lanes:
          $ref: '#/components/schemas/LaneStats'
          description: |-
            Occupancy of each lane (`small`: plans, figures of one plan, coarse
            grids; `study`: studies, batches, experiments, calibrations, long
            simulations, dense grids).
        status:
          type: string
          description: |-
            `ready`, `saturated` (the small lane's workers and queue are full: a
            new plan would be refused) or `draining` (shutting down).
    RegionSpec:
      type: object
      description: A task-space box.
      required:
      - x
      - y
      properties:
        x:
          type: array
          items:
            type: number
            format: double
          description: '`[x_min, x_max]` [m].'
          maxItems: 2
          minItems: 2
        y:
          type: array
          items:
            type: number
            format: double
          description: '`[y_min, y_max]` [m].'
          maxItems: 2
          minItems: 2
      additionalProperties: false
    Rejected:
      type: object
      description: A measurement the fit left out.
      required:
      - index
      - reason
      properties:
        index:
          type: integer
          format: int32
          description: Index in `measurements` (0-based).
          minimum: 0
        reason:
          type: string
          description: Why its pose is not a stable rest pose of the fitted model.
    Residual:
      type: object
      description: How one measurement fits the fitted model.
      required:
      - torque
      properties:
        joints:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: |-
            Predicted rest pose on the fitted model minus the measured one
            [rad]; `null` when the fitted model has no stable rest point there.
        point:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: The same as end points [m].
        torque:
          type: array
          items:
            type: number
            format: double
          description: |-
            `W(θ_m) v_m` on the fitted model at the measured pose [N m]: zero for
            a perfect fit (Eq. 12).
    RestPose:
      type: object
      description: A rest pose.
      required:
      - joints
      - point
      properties:
        joints:
          type: array
          items:
            type: number
            format: double
          description: '`[θ1, θ2]` [rad].'
        point:
          type: array
          items:
            type: number
            format: double
          description: End point `[x, y]` [m].
    RigLimits:
      type: object
      description: A rig's tension limits, declared by its controller PC.
      required:
      - v_min
      - v_max
      - slew
      - safe
      properties:
        safe:
          type: array
          items:
            type: number
            format: double
          description: |-
            The rig's safe set-point [N], within `[v_min, v_max]`: where the
            watchdog, an e-stop and the end of every execution leave it.
        slew:
          type: number
          format: double
          description: Largest rate of change of any muscle's set-point [N/s].
        v_max:
          type: array
          items:
            type: number
            format: double
          description: Highest tension per muscle [N].
        v_min:
          type: array
          items:
            type: number
            format: double
          description: Lowest tension per muscle [N] (a pretension, or 0).
      additionalProperties: false
      example:
        safe:
        - 0.0
        - 0.0
        - 0.0
        - 0.0
        - 0.0
        - 0.0
        slew: 2000.0
        v_max:
        - 500.0
        - 500.0
        - 500.0
        - 500.0
        - 500.0
        - 500.0
        v_min:
        - 0.0
        - 0.0
        - 0.0
        - 0.0
        - 0.0
        - 0.0
    RigStatus:
      type: object
      description: One connected rig.
      required:
      - rig
      - session
      - connected
      - limits
      - sink
      - setpoint
      - state
      properties:
        connected:
          type: number
          format: double
          description: When the session started [Unix s].
        execution:
          type:
          - integer
          - 'null'
          format: int64
          description: Running execution, if any.
          minimum: 0
        limits:
          $ref: '#/components/schemas/RigLimits'
          description: Effective limits.
        rig:
          type: string
          description: Rig id.
        session:
          type: integer
          format: int64
          description: Session id.
          minimum: 0
        setpoint:
          type: array
          items:
            type: number
            format: double
          description: Last set-point the client reported or the server sent [N].
        sink:
          type: string
          description: Sink kind the client reported.
        state:
          $ref: '#/components/schemas/LinkState'
          description: Client's link state from its last heartbeat.
        telemetry:
          oneOf:
          - $ref: '#/components/schemas/Telemetry'
            description: Telemetry from the last heartbeat (simulated rigs).
          - type: 'null'
    RobustnessReport:
      type: object
      description: The answer of a study.
      required:
      - samples
      - seed
      - methods
      properties:
        methods:
          $ref: '#/components/schemas/MethodStudies'
          description: One study per method asked for.
        plants:
          type:
          - array
          - 'null'
          items:
            $ref: '#/components/schemas/SampleRecord'
          description: |-
            With `include_samples`: every plant with its metrics and end points,
            in draw order.
        samples:
          type: integer
          format: int32
          description: Plants drawn.
          minimum: 0
        seed:
          type: integer
          format: int64
          description: The seed used.
          minimum: 0
    RobustnessSpec:
      type: object
      description: |-
        What a study draws and runs; the `robustness` field of a request to
        `POST /v1/robustness`.
      properties:
        include_samples:
          type: boolean
          description: |-
            Also return every plant (in `arm` format) with each method's metrics
            and end point, so any sample can be replayed through `POST /v1/plan`
            with `plant`.
        methods:
          type:
          - array
          - 'null'
          items:
            $ref: '#/components/schemas/Method'
          description: |-
            Methods to plan and run on every plant, each at most once; the
            request's `method` must be among them. Omitted → the request's
            `method` and the default methods (`conventional`, `shaped`), so a
            tracking request studies all three.
        perturbation:
          $ref: '#/components/schemas/PerturbationSpec'
          description: Standard deviations of the plant's errors against `arm`.
        samples:
          type: integer
          format: int32
          description: Random plants to draw, 1–5,000.
          default: 500
          maximum: 5000
          minimum: 1
        seed:
          type: integer
          format: int64
          description: |-
            Seed of the generator (SplitMix64, documented in docs/model.md §20):
            the same seed gives the same plants on every run and platform.
          minimum: 0
      additionalProperties: false
    SampleRecord:
      type: object
      description: One plant and what each method did on it.
      required:
      - plant
      properties:
        conventional:
          oneOf:
          - $ref: '#/components/schemas/Metrics'
            description: The conventional method's metrics on it (`null` if it failed).
          - type: 'null'
        end_points:
          $ref: '#/components/schemas/EndPoints'
          description: Where each method's end point was at the end of the simulation.
        plant:
          $ref: '#/components/schemas/ArmSpec'
          description: The plant, ready to send as a request's `plant`.
        shaped:
          oneOf:
          - $ref: '#/components/schemas/Metrics'
            description: The shaped method's metrics on it.
          - type: 'null'
        tracking:
          oneOf:
          - $ref: '#/components/schemas/Metrics'
            description: The tracking method's metrics on it.
          - type: 'null'
    Sensitivity:
      type: object
      description: |-
        How far the rest point drifts when the rig's attachment points differ
        from the model's (docs/model.md §19): the linearisation of
        `W(θ; p) v = 0` at the goal, `δx = J K⁻¹ S(v) δp`.
      properties:
        bound_per_mm:
          type:
          - number
          - 'null'
          format: double
          description: |-
            The bound the optimiser kept, `max_sensitivity` resolved to m per mm
            (a relative bound times the conventional tension's
            `certified_per_mm`); omitted without `max_sensitivity`.
        certified_per_mm:
          type:
          - number
          - 'null'
          format: double
          description: |-
            The certified bound `‖J‖₂ ‖diag(g) v‖ / λ_min(K(v)) · 1e-3` ≥
            `drift_per_mm` [m per mm] (`g_j = ‖∂w_j/∂p_j‖_F`), the quantity
            `max_sensitivity` bounds; `null` with `drift_per_mm`.
        drift_per_mm:
          type:
          - number
          - 'null'
          format: double
          description: |-
            RMS end-point drift of the rest point for independent errors of
            1 mm in each of the 24 attachment coordinates, `‖J K⁻¹ S(v)‖_F ·
            1e-3` [m per mm]; `null` when the goal is not a stable equilibrium
            (`K` not positive definite).
        muscles:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: |-
            Each muscle's share of the squared drift, m1..m6 (sums to 1);
            `null` with `drift_per_mm`.
    SensitivityBound:
      oneOf:
      - type: object
        description: |-
          At most this certified drift [m of end point per mm of error in
          every attachment coordinate].
        required:
        - absolute
        properties:
          absolute:
            type: number
            format: double
            description: |-
              At most this certified drift [m of end point per mm of error in
              every attachment coordinate].
        example: 0.05
      - type: object
        description: |-
          At most this multiple of the certified drift of the conventional
          tension `N(θd)·50·1` (Eq. 28) at the same goal; `1.2` lets the shaped
          plan be 20 % less robust than PTP control at worst.
        required:
        - relative
        properties:
          relative:
            type: number
            format: double
            description: |-
              At most this multiple of the certified drift of the conventional
              tension `N(θd)·50·1` (Eq. 28) at the same goal; `1.2` lets the shaped
              plan be 20 % less robust than PTP control at worst.
        example: 1.2
      description: A bound on the certified rest-point drift of a shaped plan.
    ServerHeartbeat:
      type: object
      description: Server `heartbeat`.
      required:
      - time
      - last_seq
      properties:
        last_seq:
          type: integer
          format: int64
          description: 'Last frame `seq` sent in this session (0: none yet).'
          minimum: 0
        time:
          type: number
          format: double
          description: Seconds since the session started.
    ServerMessage:
      oneOf:
      - $ref: '#/components/schemas/ServerMessageWelcome'
      - $ref: '#/components/schemas/ServerMessageFrame'
      - $ref: '#/components/schemas/ServerMessageHeartbeat'
      - $ref: '#/components/schemas/ServerMessageExecution'
      - $ref: '#/components/schemas/ServerMessageEstop'
      description: Messages from the server.
      discriminator:
        propertyName: type
        mapping:
          estop: '#/components/schemas/ServerMessageEstop'
          execution: '#/components/schemas/ServerMessageExecution'
          frame: '#/components/schemas/ServerMessageFrame'
          heartbeat: '#/components/schemas/ServerMessageHeartbeat'
          welcome: '#/components/schemas/ServerMessageWelcome'
    ServerMessageEstop:
      allOf:
      - $ref: '#/components/schemas/EstopNotice'
      - type: object
        required:
        - type
        properties:
          type:
            type: string
            enum:
            - estop
      description: 'Emergency stop: go to the safe set-point now, without a ramp.'
    ServerMessageExecution:
      allOf:
      - $ref: '#/components/schemas/ExecutionNotice'
      - type: object
        required:
        - type
        properties:
          type:
            type: string
            enum:
            - execution
      description: An execution started or ended on this rig.
    ServerMessageFrame:
      allOf:
      - $ref: '#/components/schemas/Frame'
      - type: object
        required:
        - type
        properties:
          type:
            type: string
            enum:
            - frame
      description: A set-point.
    ServerMessageHeartbeat:
      allOf:
      - $ref: '#/components/schemas/ServerHeartbeat'
      - type: object
        required:
        - type
        properties:
          type:
            type: string
            enum:
            - heartbeat
      description: Liveness.
    ServerMessageWelcome:
      allOf:
      - $ref: '#/components/schemas/Welcome'
      - type: object
        required:
        - type
        properties:
          type:
            type: string
            enum:
            - welcome
      description: Answer to a valid hello.
    Simulate:
      oneOf:
      - type: boolean
        description: '`true` → default options; `false` → no simulation.'
      - $ref: '#/components/schemas/SimulateOptions'
        description: Explicit options.
      description: '`simulate`: `true`/`false`, or options.'
    SimulateOptions:
      type: object
      description: Simulation options (docs/model.md §14).
      properties:
        dt:
          type: number
          format: double
          description: Output step [s], at least 1e-4; at most 100 001 output samples (`t = 0` and `t = duration` included).
          default: 0.001
          minimum: 0.0001
        duration:
          type: number
          format: double
          description: Horizon [s], at most 60.
          default: 5.0
          maximum: 60
          minimum: 0.001
        integrator:
          $ref: '#/components/schemas/IntegratorKind'
          description: Integrator.
      additionalProperties: false
    SimulationReport:
      type: object
      description: A simulated motion.
      required:
      - t
      - theta
      - x
      properties:
        t:
          type: array
          items:
            type: number
            format: double
          description: Sample times [s].
        theta:
          type: array
          items:
            type: array
            items:
              type: number
              format: double
          description: Joint angles [rad].
        x:
          type: array
          items:
            type: array
            items:
              type: number
              format: double
          description: End-point positions [m].
    SinkFrame:
      type: object
      description: 'A set-point as the rig receives it (module docs: layouts).'
      required:
      - seq
      - server_seq
      - t
      - tension
      - phase
      - limited
      - source
      properties:
        limited:
          type: boolean
          description: Whether the bridge clamped or slew-limited this set-point.
        phase:
          $ref: '#/components/schemas/Phase'
          description: Phase.
        seq:
          type: integer
          format: int64
          description: 'Bridge output counter: +1 per frame, never reset while the bridge runs.'
          minimum: 0
        server_seq:
          type: integer
          format: int64
          description: The server frame's `seq` (the last one seen, for local frames).
          minimum: 0
        source:
          $ref: '#/components/schemas/FrameSource'
          description: Origin of the frame.
        t:
          type: number
          format: double
          description: Execution time [s].
        tension:
          type: array
          items:
            type: number
            format: double
          description: Tension m1..m6 [N], within the rig's limits.
    Solver:
      type: string
      description: Optimiser for the shaped method.
      enum:
      - socp
      - nelder_mead
    StabilityReport:
      type: object
      description: Local shape of the potential at the goal.
      required:
      - hessian
      - eigenvalues
      - stable
      properties:
        eigenvalues:
          type: array
          items:
            type: number
            format: double
          description: Its eigenvalues, ascending.
        hessian:
          type: array
          items:
            type: array
            items:
              type: number
              format: double
          description: '`∇²P(θd)` [N m/rad].'
        stable:
          type: boolean
          description: Whether the goal is a strict local minimum of P.
    StudyResponse:
      allOf:
      - $ref: '#/components/schemas/RobustnessReport'
        description: The study, exactly as without `figure`.
      - type: object
        properties:
          figure:
            type:
            - string
            - 'null'
            description: |-
              With `?figure=true`: the figure of `POST /v1/plot/robustness` for the
              same request (SVG 1.1), drawn from these plants.
      description: The study, and with `?figure=true` its figure.
    Telemetry:
      type: object
      description: |-
        State of a simulated rig (the `sim` sink). A real rig is sensor-less
        (the point of the paper) and sends none.
      required:
      - t
      - joint
      - joint_velocity
      - end_point
      properties:
        end_point:
          type: array
          items:
            type: number
            format: double
          description: End-point position, Eq. (6) [m].
        joint:
          type: array
          items:
            type: number
            format: double
          description: Joint angles [rad].
        joint_velocity:
          type: array
          items:
            type: number
            format: double
          description: Joint velocities [rad/s].
        t:
          type: number
          format: double
          description: Simulated time since the sink started [s].
    Terminal:
      oneOf:
      - $ref: '#/components/schemas/TerminalMethod'
        description: The tension of another method for the same request.
      - type: array
        items:
          type: number
          format: double
        description: '`N(θd) k_e` of this arbitrary vector [N].'
        maxItems: 6
        minItems: 6
      description: The terminal tension of a tracking plan.
    TerminalMethod:
      type: string
      description: Which method's constant tension a tracking plan ends on.
      enum:
      - shaped
      - conventional
    TimingStats:
      type: object
      description: Send-side timing of an execution's frames, measured by the server.
      required:
      - intervals
      - mean_ms
      - std_ms
      - min_ms
      - max_ms
      - skipped
      properties:
        intervals:
          type: integer
          format: int64
          description: Number of intervals measured (frames − 1).
          minimum: 0
        max_ms:
          type: number
          format: double
          description: Longest interval [ms].
        mean_ms:
          type: number
          format: double
          description: Mean interval between frames [ms].
        min_ms:
          type: number
          format: double
          description: Shortest interval [ms].
        skipped:
          type: integer
          format: int64
          description: |-
            Ticks skipped because the sender fell behind (their set-points were
            never sent; the next frame carries the then-current one).
          minimum: 0
        std_ms:
          type: number
          format: double
          description: Standard deviation of the interval (the jitter) [ms].
    Welcome:
      type: object
      description: '`welcome`.'
      required:
      - protocol
      - rig
      - session
      - heartbeat_ms
      - timeout_ms
      - limits
      properties:
        heartbeat_ms:
          type: integer
          format: int64
          description: Heartbeat interval expected from the client [ms].
          minimum: 0
        limits:
          $ref: '#/components/schemas/RigLimits'
          description: 'Effective limits: the rig''s intersected with the server''s.'
        protocol:
          type: integer
          format: int32
          description: Server's [`PROTOCOL_VERSION`].
          minimum: 0
        rig:
          type: string
          description: The rig id of this session.
        session:
          type: integer
          format: int64
          description: Session id (unique per server process).
          minimum: 0
        timeout_ms:
          type: integer
          format: int64
          description: Silence after which either side gives up on the other [ms].
          minimum: 0
  securitySchemes:
    bridge_token:
      type: http
      scheme: bearer
      description: A token of the server's credentials file (an operator's or a rig's), or its MUSCULOPLAN_BRIDGE_TOKEN
tags:
- name: planning
  description: Plans, batches and potential grids (CPU work, bounded pool)
- name: calibration
  description: The muscle arrangement fitted to measured rest poses, and the tensions to measure them with
- name: presets
  description: The default arm and the paper's scenarios
- name: operations
  description: Health, readiness, metrics, this document
- name: bridge
  description: 'Motor bridge: a controller PC''s WebSocket per rig, executions streaming a plan''s tension as set-point frames `{"seq", "t", "tension": [6], "phase": "ramp"|"hold"|"release"|"safe"}`, e-stop, and the execution journal. Every bridge route needs `Authorization: Bearer TOKEN` of a credential of its role (a rig''s own credential for its socket, an operator''s for the rest; any for the e-stop; 403 `forbidden` otherwise); without a configured credential they answer 503 `bridge_disabled`.'
