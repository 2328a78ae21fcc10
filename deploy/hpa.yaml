# Scale on CPU: planning is CPU-bound and each replica plans on as many threads as it has
# cores (PLANNER_PLANNER_CONCURRENCY).
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: gridplanner
spec:
  scaleTargetRef: {apiVersion: apps/v1, kind: Deployment, name: gridplanner}
  minReplicas: 2
  maxReplicas: 20
  metrics:
    - type: Resource
      resource:
        name: cpu
        target: {type: Utilization, averageUtilization: 70}
