apiVersion: v1
kind: Service
metadata:
  name: unigrasp
  labels:
    app.kubernetes.io/name: unigrasp
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: unigrasp
  ports:
    - {name: http, port: 80, targetPort: http, protocol: TCP}
