# Stateless: every replica loads the weights baked into the image and answers on its own.
# Probe and resource figures are measured; docs/deploy.md says how and how to re-measure them.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: graspseg
spec:
  replicas: 2
  revisionHistoryLimit: 3
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 0
      maxSurge: 1
  selector:
    matchLabels:
      app.kubernetes.io/component: server
  template:
    metadata:
      labels:
        app.kubernetes.io/component: server
    spec:
      # uvicorn drains requests in flight on SIGTERM for up to 30 s; the pod gets a little more
      terminationGracePeriodSeconds: 40
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: graspseg
          image: localhost/graspseg:1.12.0
          imagePullPolicy: IfNotPresent
          ports:
            - name: http
              containerPort: 8000
          envFrom:
            - configMapRef:
                name: graspseg-settings
          env:
            - name: GRASPSEG_API_KEY
              valueFrom:
                secretKeyRef:
                  name: graspseg-api-key
                  key: api-key
                  optional: true
          # /healthz: the process answers (restart it if not); /readyz: the weights are loaded and
          # the queue has room (send it traffic); the startup probe covers loading the weights.
          startupProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 2
            timeoutSeconds: 2
            failureThreshold: 30
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          # stop routing to the pod before it stops accepting: endpoints take a moment to update
          lifecycle:
            preStop:
              exec:
                command: ["sleep", "5"]
          resources:
            requests:
              cpu: "2"
              memory: 768Mi
            limits:
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: tmp
              mountPath: /tmp
      volumes:
        # large multipart uploads spool to /tmp; the root file system stays read-only
        - name: tmp
          emptyDir:
            sizeLimit: 256Mi
