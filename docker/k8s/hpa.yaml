# More pods when the CPU is busy: a grasp request is CPU work bound by UNIGRASP_MAX_CONCURRENCY per pod.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: unigrasp
  labels:
    app.kubernetes.io/name: unigrasp
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: unigrasp
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target: {type: Utilization, averageUtilization: 70}
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 0
      policies: [{type: Pods, value: 2, periodSeconds: 60}]
    scaleDown:
      stabilizationWindowSeconds: 300
      policies: [{type: Pods, value: 1, periodSeconds: 120}]
