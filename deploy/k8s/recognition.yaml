# vantage-recognition: the stateless recognition server. Any replica can serve
# any call, so it scales with `replicas` (each replica trains or loads its own
# database). Namespace-free: `kubectl apply -k deploy/k8s -n NAMESPACE`.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: recognition
  labels:
    app.kubernetes.io/name: vantage-recognition
    app.kubernetes.io/component: recognition
spec:
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: vantage-recognition
  template:
    metadata:
      labels:
        app.kubernetes.io/name: vantage-recognition
        app.kubernetes.io/component: recognition
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      terminationGracePeriodSeconds: 15  # > --shutdown-grace-s (5 s by default)
      containers:
        - name: recognition
          image: vantage:latest
          imagePullPolicy: IfNotPresent
          # The image's entrypoint is the `vantage` CLI; run the server instead.
          # The server's defaults listen on 127.0.0.1 only, so listen on all
          # interfaces; the ports are its defaults (server/recognition_main.cpp).
          command: ["vantage-recognition"]
          args:
            - --listen=0.0.0.0:50051
            - --metrics-listen=0.0.0.0:9464
            - --cache-dir=/var/cache/vantage
            - --threads=2  # = the CPU request; the default would be the node's core count
          ports:
            - name: grpc
              containerPort: 50051
            - name: metrics
              containerPort: 9464
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
            limits:
              memory: 4Gi
          volumeMounts:
            - name: cache
              mountPath: /var/cache/vantage
          # grpc.health.v1 through Kubernetes' native gRPC probe (1.24+). The
          # server reports NOT_SERVING while it loads or trains its database
          # (about 2 min on 2 cores on a first start), so the startup probe
          # allows 15 min before the liveness probe takes over.
          startupProbe:
            grpc:
              port: 50051
            periodSeconds: 10
            failureThreshold: 90
          readinessProbe:
            grpc:
              port: 50051
              service: vantage.v1.RecognitionService
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 50051
            periodSeconds: 20
            timeoutSeconds: 5
            failureThreshold: 3
      volumes:
        # The trained database (~440 MB) is cached here. emptyDir survives
        # container restarts but not a new pod; for a cache that outlives pods,
        # replace it with a PersistentVolumeClaim (one per replica).
        - name: cache
          emptyDir:
            sizeLimit: 2Gi
---
apiVersion: v1
kind: Service
metadata:
  name: recognition
  labels:
    app.kubernetes.io/name: vantage-recognition
    app.kubernetes.io/component: recognition
spec:
  selector:
    app.kubernetes.io/name: vantage-recognition
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      appProtocol: grpc
    - name: metrics
      port: 9464
      targetPort: metrics
