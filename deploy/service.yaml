apiVersion: v1
kind: Service
metadata:
  name: gridplanner
spec:
  selector: {app: gridplanner}
  ports:
    - {name: http, port: 80, targetPort: http}
