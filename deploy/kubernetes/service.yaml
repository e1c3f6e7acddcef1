# A plain ClusterIP service: the planner has no session affinity to keep.
apiVersion: v1
kind: Service
metadata:
  name: musculoplan
  labels:
    app.kubernetes.io/name: musculoplan
spec:
  selector:
    app.kubernetes.io/name: musculoplan
  ports:
    - name: http
      port: 80
      targetPort: http
