# Loads the dashboards in deploy/grafana/dashboards/, which compose.yaml
# mounts at /var/lib/grafana/dashboards.
apiVersion: 1
providers:
  - name: vantage
    folder: Vantage
    type: file
    disableDeletion: true
    allowUiUpdates: false
    updateIntervalSeconds: 30
    options:
      path: /var/lib/grafana/dashboards
      foldersFromFilesStructure: false
