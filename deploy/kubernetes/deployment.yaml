# The stateless planner: any replica answers any plan, batch or study.
# The motor bridge is NOT stateless (a rig's session and its journal live
# on one server): run it as a separate single-replica deployment, or on
# the lab's own machine (docs/scaling.md).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: musculoplan
  labels:
    app.kubernetes.io/name: musculoplan
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: musculoplan
  template:
    metadata:
      labels:
        app.kubernetes.io/name: musculoplan
    spec:
      # The drain of a replaced pod (docs/scaling.md, "Rolling updates"):
      # preStop sleep (3 s, still serving while the endpoint removal
      # propagates) + MUSCULOPLAN_DRAIN_GRACE_MS (5 s: /readyz 503 draining,
      # stragglers 503 + Retry-After) + the compute limit
      # (MUSCULOPLAN_TIMEOUT_MS, 30 s: in-flight work finishes) + 2 s of
      # margin. Shorter, and the kubelet's SIGKILL cuts a study off.
      terminationGracePeriodSeconds: 40
      securityContext:
        runAsNonRoot: true
        runAsUser: 65532
        runAsGroup: 65532
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: musculoplan
          image: musculoplan:latest
          imagePullPolicy: IfNotPresent
          args: ["serve"]
          ports:
            - name: http
              containerPort: 8080
          env:
            - name: MUSCULOPLAN_LISTEN
              value: "0.0.0.0:8080"
            # One worker per core of the CPU limit, plus one for the
            # hand-off between jobs (README: --workers).
            - name: MUSCULOPLAN_WORKERS
              value: "3"
            # The study lane's own workers: studies, batches, experiments,
            # calibrations, long simulations and dense grids never hold the
            # workers above (docs/reliability.md, "Lanes").
            - name: MUSCULOPLAN_STUDY_WORKERS
              value: "3"
            - name: MUSCULOPLAN_QUEUE
              value: "64"
            - name: MUSCULOPLAN_TIMEOUT_MS
              value: "30000"
            # After SIGTERM: keep accepting for 5 s with /readyz at 503
            # draining, so two failed readiness probes (every 2 s) fit in it.
            - name: MUSCULOPLAN_DRAIN_GRACE_MS
              value: "5000"
            - name: MUSCULOPLAN_LOG_FORMAT
              value: json
            - name: RUST_LOG
              value: info
          # Measured on the 2-core development machine (docs/scaling.md):
          # 11 MB resident idle, 47 MB at the peak of a 1,000,000-cell
          # potential grid; one plan takes a core for 0.5–2 ms, a
          # 1,000-plant study both cores for about 1.5 s.
          resources:
            requests:
              cpu: 500m
              memory: 64Mi
            limits:
              cpu: "2"
              memory: 512Mi
          # SIGTERM comes after this hook: the 3 s let the endpoint
          # controllers and kube-proxy stop routing here while the server
          # still answers normally. The image has no shell, hence the
          # kubelet's own sleep action rather than `exec: sleep`.
          lifecycle:
            preStop:
              sleep:
                seconds: 3
          # 503 while the small lane is full (a new plan would be refused)
          # or the server drains; a full study lane alone keeps it ready.
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 2
            failureThreshold: 2
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            initialDelaySeconds: 5
            periodSeconds: 15
            failureThreshold: 3
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
