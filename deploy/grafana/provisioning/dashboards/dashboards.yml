apiVersion: 1
providers:
  - name: lidarcast
    folder: lidarcast
    type: file
    options:
      path: /var/lib/grafana/dashboards
