# Each pod (completion index 0..completions-1, in $JOB_COMPLETION_INDEX) labels every
# completions-th file of the list and writes one JSON per file and a summary under /data/labels.
# A pod fails (and is retried, up to the backoff limit) when any of its files cannot be read.
apiVersion: batch/v1
kind: Job
metadata:
  name: graspseg-batch
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimitPerIndex: 1
  maxFailedIndexes: 4
  ttlSecondsAfterFinished: 86400
  template:
    spec:
      restartPolicy: Never
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: segment
          image: localhost/graspseg:1.12.0
          command: ["graspseg-segment", "--list", "/etc/graspseg/files.txt", "--shard-count", "4", "--out", "/data/labels"]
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
            - name: files
              mountPath: /etc/graspseg
              readOnly: true
            - name: data
              mountPath: /data
      volumes:
        - name: files
          configMap:
            name: graspseg-batch-files
        # a shared volume holding the scans and receiving the labels
        - name: data
          persistentVolumeClaim:
            claimName: graspseg-scans
