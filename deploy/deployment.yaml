# Stateless replicas of the planning service. Maps, their versions and zones live in the
# shared Redis (redis.yaml; PLANNER_STORE_URL), so every replica plans on the same latest
# version. Without PLANNER_STORE_URL each replica keeps its own maps in /data (an
# emptyDir here): see docs/DEPLOY.md.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: gridplanner
  labels: {app: gridplanner}
spec:
  replicas: 2
  selector:
    matchLabels: {app: gridplanner}
  template:
    metadata:
      labels: {app: gridplanner}
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      terminationGracePeriodSeconds: 40      # > uvicorn's 30 s graceful drain
      containers:
        - name: planner
          image: gridplanner:0.1.0
          ports:
            - {name: http, containerPort: 8000}
          env:
            - {name: PLANNER_PLANNER_CONCURRENCY, value: "2"}   # = the CPU limit
            - {name: PLANNER_QUEUE_LIMIT, value: "32"}
            - {name: PLANNER_MAX_TIMEOUT_MS, value: "30000"}
            - {name: PLANNER_STORE_URL, value: "redis://gridplanner-redis:6379/0"}
            - name: PLANNER_API_KEY
              valueFrom: {secretKeyRef: {name: gridplanner, key: api-key, optional: true}}
          resources:
            requests: {cpu: "2", memory: 1Gi}
            limits: {cpu: "2", memory: 2Gi}
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            initialDelaySeconds: 20
            periodSeconds: 10
            timeoutSeconds: 1
            failureThreshold: 3
          volumeMounts:
            - {name: data, mountPath: /data}
            # writable scratch: numba's kernel cache is copied here at start (NUMBA_CACHE_DIR)
            - {name: tmp, mountPath: /tmp}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
      volumes:
        - name: data
          emptyDir: {}
        - name: tmp
          emptyDir: {medium: Memory, sizeLimit: 64Mi}
