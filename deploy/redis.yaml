# The shared map store: one Redis with an append-only file fsynced on every write, so an
# acknowledged map version survives a Redis crash or restart (docs/DEPLOY.md). A managed
# Redis (ElastiCache, Memorystore, Azure Cache) with persistence does as well: point
# PLANNER_STORE_URL at it and leave this file out.
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: gridplanner-redis
  labels: {app: gridplanner-redis}
spec:
  serviceName: gridplanner-redis
  replicas: 1
  selector:
    matchLabels: {app: gridplanner-redis}
  template:
    metadata:
      labels: {app: gridplanner-redis}
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 999
        runAsGroup: 999
        fsGroup: 999
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: redis
          image: redis:7.2
          args: ["--appendonly", "yes", "--appendfsync", "always", "--save", "",
                 "--dir", "/data", "--maxmemory-policy", "noeviction"]
          ports:
            - {name: redis, containerPort: 6379}
          resources:
            requests: {cpu: 250m, memory: 512Mi}
            limits: {cpu: "1", memory: 2Gi}
          readinessProbe:
            exec: {command: ["redis-cli", "ping"]}
            periodSeconds: 5
          livenessProbe:
            tcpSocket: {port: redis}
            initialDelaySeconds: 10
            periodSeconds: 10
          volumeMounts:
            - {name: data, mountPath: /data}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests: {storage: 10Gi}
---
apiVersion: v1
kind: Service
metadata:
  name: gridplanner-redis
  labels: {app: gridplanner-redis}
spec:
  selector: {app: gridplanner-redis}
  ports:
    - {name: redis, port: 6379, targetPort: redis}
