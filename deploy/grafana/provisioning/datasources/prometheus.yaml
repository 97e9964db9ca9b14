# The Prometheus of deploy/compose.yaml, the datasource of the Vantage
# dashboard (which refers to it by uid).
apiVersion: 1
datasources:
  - name: Prometheus
    uid: vantage-prometheus
    type: prometheus
    access: proxy
    url: http://prometheus:9090
    isDefault: true
    editable: false
