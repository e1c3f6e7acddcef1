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
        Readiness: 200 when a plan would be admitted now; 503 when the pool and
        its queue are full or the server is shutting down, so that a load
        balancer routes elsewhere.
      operationId: readyz
      responses:
        '200':
          description: Ready
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Readiness'
              example:
                pool:
                  busy: 0
                  queue: 64
                  queued: 0
                  workers: 2
                status: ready
        '503':
          description: Saturated or draining
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Readiness'
              example:
                pool:
                  busy: 1
                  queue: 64
                  queued: 0
                  workers: 2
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
                  message: EOF while parsing an object at line 1 column 19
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
          description: Missing or non-JSON Content-Type
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: unsupported_media_type
                  message: 'expected a body with Content-Type: application/json'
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
                      message: no tension satisfies v_min ≤ v ≤ v_max
                invalid_request:
                  value:
                    error:
                      code: invalid_request
                      field: sample
                      message: unknown field `sample`, expected one of `arm`, `start`, `goal`, ...
                not_finite:
                  value:
                    error:
                      code: not_finite
                      field: goal[0]
                      message: number out of range at line 1 column 37
                out_of_range:
                  value:
                    error:
                      code: out_of_range
                      field: arrival_time
                      message: arrival_time must be in 0.001..=60 s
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
  /v1/defaults:
    get:
      tags:
      - presets
      summary: |-
        The default arm (Table 1) and muscle arrangement (design.md §2), exactly
        as a request's `arm` field would carry them: edit and send back.
      operationId: defaults
      responses:
        '200':
          description: The default `arm`
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ArmSpec'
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
                  message: EOF while parsing an object at line 1 column 19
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
          description: Missing or non-JSON Content-Type
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: unsupported_media_type
                  message: 'expected a body with Content-Type: application/json'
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
                      message: no tension satisfies v_min ≤ v ≤ v_max
                invalid_request:
                  value:
                    error:
                      code: invalid_request
                      field: sample
                      message: unknown field `sample`, expected one of `arm`, `start`, `goal`, ...
                not_finite:
                  value:
                    error:
                      code: not_finite
                      field: goal[0]
                      message: number out of range at line 1 column 37
                out_of_range:
                  value:
                    error:
                      code: out_of_range
                      field: arrival_time
                      message: arrival_time must be in 0.001..=60 s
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
        Draw a figure: the request is planned with both methods (shaped and
        conventional, `k_e` as given or `50·1`) and drawn as `path` (end-point
        paths with the arm and its muscles, Figs. 4/8), `timeseries` (x and y
        against time with the 5% band, Figs. 5/9), `tension` (the six tensions
        against `v_min`/`v_max`, Figs. 6/10) or `potential` (the potential field
        of Eq. 14 with the paths, Figs. 7/11). The simulation is run even if the
        request turns it off; the potential figure uses the request's grid
        (capped at 120 points per axis) or a default box around start and goal.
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
        example: path
      requestBody:
        description: The same body as `POST /v1/plan`; its `method` is ignored (both are drawn).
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
                  message: EOF while parsing an object at line 1 column 19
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
                  message: unknown plot kind `fig7`; expected one of path, timeseries, tension, potential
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
          description: Missing or non-JSON Content-Type
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: unsupported_media_type
                  message: 'expected a body with Content-Type: application/json'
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
                      message: no tension satisfies v_min ≤ v ≤ v_max
                invalid_request:
                  value:
                    error:
                      code: invalid_request
                      field: sample
                      message: unknown field `sample`, expected one of `arm`, `start`, `goal`, ...
                not_finite:
                  value:
                    error:
                      code: not_finite
                      field: goal[0]
                      message: number out of range at line 1 column 37
                out_of_range:
                  value:
                    error:
                      code: out_of_range
                      field: arrival_time
                      message: arrival_time must be in 0.001..=60 s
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
                  message: EOF while parsing an object at line 1 column 19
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
          description: Missing or non-JSON Content-Type
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
              example:
                error:
                  code: unsupported_media_type
                  message: 'expected a body with Content-Type: application/json'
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
                      message: no tension satisfies v_min ≤ v ≤ v_max
                invalid_request:
                  value:
                    error:
                      code: invalid_request
                      field: sample
                      message: unknown field `sample`, expected one of `arm`, `start`, `goal`, ...
                not_finite:
                  value:
                    error:
                      code: not_finite
                      field: goal[0]
                      message: number out of range at line 1 column 37
                out_of_range:
                  value:
                    error:
                      code: out_of_range
                      field: arrival_time
                      message: arrival_time must be in 0.001..=60 s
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
        The paper's scenarios (design.md §6): `fig4` and `table3-a` ..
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
                  message: 'no scenario `fig5`; known: fig4, table3-a, ...'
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
        body:
          type: integer
          format: int32
          description: 0 = base, 1 = link 1 (frame at the shoulder), 2 = link 2 (frame at the elbow).
          maximum: 2
          minimum: 0
      additionalProperties: false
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
      description: 'A tension bound: the same for every muscle, or one per muscle (m1..m6).'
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
    ErrorDetail:
      type: object
      description: Machine-readable error.
      required:
      - code
      - message
      properties:
        code:
          type: string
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
            minimum: 0
          description: '`[nx, ny]` points; `nx·ny` ≤ 1 000 000.'
        x:
          type: array
          items:
            type: number
            format: double
          description: '`[x_min, x_max]` [m].'
        y:
          type: array
          items:
            type: number
            format: double
          description: '`[y_min, y_max]` [m].'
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
    IntegratorKind:
      type: string
      description: ODE integrator.
      enum:
      - dp45
      - rk4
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
    Method:
      type: string
      description: Planning method.
      enum:
      - shaped
      - conventional
    Metrics:
      type: object
      description: Path metrics (design.md §5).
      required:
      - final_error
      - max_deviation
      - rms_path_error
      - peak_speed
      - converged
      properties:
        converged:
          type: boolean
          description: Whether it settled and ended within 1 mm of the goal.
        final_error:
          type: number
          format: double
          description: '`|x(end) − xf|` [m].'
        max_deviation:
          type: number
          format: double
          description: Largest distance from the straight segment `x0 → xf` [m].
        peak_speed:
          type: number
          format: double
          description: Peak end-point speed [m/s].
        rms_path_error:
          type: number
          format: double
          description: RMS distance to the desired path [m].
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
        evaluations:
          type: integer
          format: int32
          description: Objective evaluations (Nelder–Mead).
          minimum: 0
        gap:
          type:
          - number
          - 'null'
          format: double
          description: Duality gap (SOCP).
        iterations:
          type: integer
          format: int32
          description: Solver iterations.
          minimum: 0
        max_violation:
          type: number
          format: double
          description: Largest violation of `v_min ≤ v ≤ v_max` [N].
        objective:
          type: number
          format: double
          description: '`f(k_e)` of Eq. (17) at the answer [N m].'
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
              the default arrangement (design.md §2).
          - type: 'null'
        arrival_time:
          type: number
          format: double
          description: Arrival time `T` of the desired cubic path, Eq. (22) [s].
          default: 0.5
          maximum: 60
          minimum: 0.001
        goal:
          type: array
          items:
            type: number
            format: double
          description: Desired end-point position `xf` [m].
        k_e:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: Arbitrary vector `k_e` for the conventional method; default `50·1` (Eq. 28).
        method:
          $ref: '#/components/schemas/Method'
          description: '`shaped` (the paper''s proposed method) or `conventional` (PTP, Eq. 28).'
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
        potential:
          oneOf:
          - $ref: '#/components/schemas/GridSpec'
            description: Task-space potential grid; omitted → none.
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
      properties:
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
          description: Minimum-norm arbitrary vector giving `tension` [N].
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
        potential:
          oneOf:
          - $ref: '#/components/schemas/PotentialGrid'
            description: Potential grid, if requested.
          - type: 'null'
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
      description: Readiness and the pool's occupancy.
      required:
      - status
      - pool
      properties:
        pool:
          $ref: '#/components/schemas/PoolStats'
          description: Occupancy of the compute pool.
        status:
          type: string
          description: '`ready`, `saturated` (pool and queue full) or `draining` (shutting down).'
    Simulate:
      oneOf:
      - type: boolean
        description: '`true` → default options; `false` → no simulation.'
      - $ref: '#/components/schemas/SimulateOptions'
        description: Explicit options.
      description: '`simulate`: `true`/`false`, or options.'
    SimulateOptions:
      type: object
      description: Simulation options (design.md §5).
      properties:
        dt:
          type: number
          format: double
          description: Output step [s], at least 1e-4; at most 100 000 output samples.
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
tags:
- name: planning
  description: Plans, batches and potential grids (CPU work, bounded pool)
- name: presets
  description: The default arm and the paper's scenarios
- name: operations
  description: Health, readiness, metrics, this document
