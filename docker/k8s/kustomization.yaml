# kubectl apply -k docker/k8s   (needs a Redis at UNIGRASP_REDIS_URL, see configmap.yaml)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs:
      app.kubernetes.io/part-of: unigrasp
resources:
  - configmap.yaml
  - deployment.yaml
  - service.yaml
  - hpa.yaml
