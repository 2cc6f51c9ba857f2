# Joins the shards of indexed-job.yaml into /results/results.csv (apply once that Job has
# completed: frictionmap merge refuses a missing shard, naming it).
apiVersion: batch/v1
kind: Job
metadata:
  name: frictionmap-merge
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: frictionmap:latest
          command: ["frictionmap", "merge", "/results/shards", "--out", "/results/results.csv"]
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: frictionmap-results
