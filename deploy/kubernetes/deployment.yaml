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
      # Longer than the compute limit (MUSCULOPLAN_TIMEOUT_MS), so a replica
      # being replaced finishes its in-flight plans before it is killed.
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
            - name: MUSCULOPLAN_QUEUE
              value: "64"
            - name: MUSCULOPLAN_TIMEOUT_MS
              value: "30000"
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
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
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
