# A sharded frictionmap run as a Kubernetes Indexed Job: one pod per shard, each reading its
# index from JOB_COMPLETION_INDEX (--shard auto/N with N = completions), writing its table to a
# shared volume; merge-job.yaml joins them once this Job has completed:
#   kubectl apply -f indexed-job.yaml
#   kubectl wait --for=condition=complete job/frictionmap-shards --timeout=24h
#   kubectl apply -f merge-job.yaml
# The image must hold the frictionmap binary and the scenario (here at /scenarios); the claim
# `frictionmap-results` must be ReadWriteMany (every pod writes to it).
apiVersion: batch/v1
kind: Job
metadata:
  name: frictionmap-shards
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimitPerIndex: 2
  maxFailedIndexes: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: frictionmap:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              mkdir -p /results/shards &&
              frictionmap simulate /scenarios/map_mu_b.toml --shard auto/4
              --out /results/shards/part-${JOB_COMPLETION_INDEX}.csv
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: frictionmap-results
