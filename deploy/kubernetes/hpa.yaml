# Plans are CPU-bound and the pool answers 503 (with Retry-After) rather
# than queue without bound, so CPU utilisation is the signal to scale on.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: musculoplan
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: musculoplan
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
