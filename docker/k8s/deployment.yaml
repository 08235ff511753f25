apiVersion: apps/v1
kind: Deployment
metadata:
  name: unigrasp
  labels:
    app.kubernetes.io/name: unigrasp
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: unigrasp
  strategy:
    type: RollingUpdate
    rollingUpdate: {maxSurge: 1, maxUnavailable: 0}
  template:
    metadata:
      labels:
        app.kubernetes.io/name: unigrasp
    spec:
      # uvicorn lets in-flight requests finish for up to 30 s after SIGTERM (plus the preStop pause).
      terminationGracePeriodSeconds: 45
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: unigrasp
          image: unigrasp:0.1.0
          imagePullPolicy: IfNotPresent
          ports:
            - {name: http, containerPort: 8000, protocol: TCP}
          envFrom:
            - configMapRef: {name: unigrasp}
          env:
            # Requests doing CPU work at once = the CPU limit (rounded up), each single-threaded in BLAS,
            # OpenMP and numba, so the pod never runs more busy threads than it has CPUs (the default would
            # be the node's CPU count: the service reads its affinity mask, not the cgroup quota).
            - name: UNIGRASP_MAX_CONCURRENCY
              valueFrom:
                resourceFieldRef: {containerName: unigrasp, resource: limits.cpu, divisor: "1"}
            - {name: OMP_NUM_THREADS, value: "1"}
            - {name: OPENBLAS_NUM_THREADS, value: "1"}
            - {name: MKL_NUM_THREADS, value: "1"}
            - {name: NUMBA_NUM_THREADS, value: "1"}
            - name: UNIGRASP_API_KEYS
              valueFrom:
                secretKeyRef: {name: unigrasp-api-keys, key: keys, optional: true}
          resources:
            requests: {cpu: "2", memory: 1Gi}
            limits: {cpu: "2", memory: 2Gi}
          # Start: store, models and the warm-up grasp (numba kernels from the image's cache: ~12 s measured;
          # compiled on another CPU model: 86 s on 2 busy CPUs); up to 3 minutes before liveness takes over.
          startupProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 2
            timeoutSeconds: 3
            failureThreshold: 90
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 5
            timeoutSeconds: 5
            failureThreshold: 2
          lifecycle:
            # Let the endpoints controller take the pod out of the Service before SIGTERM stops accepting.
            preStop:
              exec: {command: ["sleep", "5"]}
          securityContext:
            allowPrivilegeEscalation: false
            capabilities: {drop: [ALL]}
            # numba reads its cache only from a writable folder (it probes it), so the root file system stays
            # writable; /opt/unigrasp/numba-cache belongs to the runtime user.
            readOnlyRootFilesystem: false
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        # With Redis as the store, /data only holds temporary upload folders.
        - name: data
          emptyDir: {sizeLimit: 1Gi}
