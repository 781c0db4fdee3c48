# A wildtwin sweep as a Kubernetes Indexed Job: `completions` pods, each
# running the shard of its JOB_COMPLETION_INDEX (0 to completions - 1) into
# its own folder on a shared volume. Kubernetes puts the index in the
# environment but not the count, so WILDTWIN_SHARD_COUNT must equal
# `completions`. A pod that fails is restarted with the same index and
# resumes: it skips the runs it finished.
#
#   kubectl apply -f cluster/k8s-sweep-job.yaml
#   kubectl wait --for=condition=complete job/wildtwin-sweep --timeout=24h
#   # then, in a pod with the volume mounted:
#   wildtwin sweep merge /results/shards/shard-* --out /results/merged
#
# The image is any with the wildtwin binary, e.g. built from this
# repository with `cargo install --path .`. As written it runs the built-in
# example sweep; for your own, mount a folder holding the sweep file and the
# site and consist files it names (paths relative to the sweep file) and
# give its path after `sweep run`.
apiVersion: batch/v1
kind: Job
metadata:
  name: wildtwin-sweep
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 3
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: sweep
          image: registry.example.com/wildtwin:latest
          command: ["sh", "-c"]
          args:
            - >-
              wildtwin sweep run
              --out /results/shards/shard-${JOB_COMPLETION_INDEX}
              --progress never
          env:
            - name: WILDTWIN_SHARD_COUNT
              value: "16"          # = completions
          resources:
            requests:
              cpu: "4"
              memory: 4Gi
            limits:
              cpu: "4"
              memory: 4Gi
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: wildtwin-results   # ReadWriteMany, shared by the pods
