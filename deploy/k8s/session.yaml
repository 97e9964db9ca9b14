# vantage-session: the stateful session server (active and interactive
# recognition). It calls the recognition server through its Service.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: session
  labels:
    app.kubernetes.io/name: vantage-session
    app.kubernetes.io/component: session
spec:
  # Exactly one replica: sessions (their beliefs) live in the memory of the
  # server process, so a second replica behind the Service would receive calls
  # for sessions it does not hold. For the same reason an update stops the old
  # pod before it starts the new one (Recreate), never two at once; sessions
  # do not survive a restart.
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: vantage-session
  template:
    metadata:
      labels:
        app.kubernetes.io/name: vantage-session
        app.kubernetes.io/component: session
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9092"
        prometheus.io/path: /metrics
    spec:
      terminationGracePeriodSeconds: 15
      containers:
        - name: session
          image: vantage:latest
          imagePullPolicy: IfNotPresent
          command: ["vantage-session"]
          args:
            - --listen=0.0.0.0:50052
            - --metrics-listen=0.0.0.0:9092
            - --recognition=recognition:50051
            - --cache-dir=/var/cache/vantage
          ports:
            - name: grpc
              containerPort: 50052
            - name: metrics
              containerPort: 9092
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
            limits:
              memory: 4Gi
          volumeMounts:
            - name: cache
              mountPath: /var/cache/vantage
          # grpc.health.v1 through Kubernetes' native gRPC probe (1.24+).
          # NOT_SERVING until the observation model is ready: on a first
          # start (empty cache) training the database and building the model
          # take ~35 min on 2 cores (server/README.md), so allow an hour.
          startupProbe:
            grpc:
              port: 50052
            periodSeconds: 10
            failureThreshold: 360
          readinessProbe:
            grpc:
              port: 50052
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 50052
            periodSeconds: 20
            timeoutSeconds: 5
            failureThreshold: 3
      volumes:
        - name: cache
          emptyDir:
            sizeLimit: 2Gi
---
apiVersion: v1
kind: Service
metadata:
  name: session
  labels:
    app.kubernetes.io/name: vantage-session
    app.kubernetes.io/component: session
spec:
  selector:
    app.kubernetes.io/name: vantage-session
  ports:
    - name: grpc
      port: 50052
      targetPort: grpc
      appProtocol: grpc
    - name: metrics
      port: 9092
      targetPort: metrics
