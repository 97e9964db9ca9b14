# Prometheus for deploy/compose.yaml: scrapes the /metrics endpoints of both
# servers (--metrics-listen) by their compose service names.
global:
  scrape_interval: 15s
  evaluation_interval: 15s

scrape_configs:
  - job_name: vantage-recognition
    metrics_path: /metrics
    static_configs:
      - targets: ["recognition:9464"]
  - job_name: vantage-session
    metrics_path: /metrics
    static_configs:
      - targets: ["session:9092"]
  - job_name: prometheus
    static_configs:
      - targets: ["localhost:9090"]
