# A long train's segmented pass on Kubernetes: an Indexed Job of
# `completions` pods, each running the shard of its JOB_COMPLETION_INDEX (0
# to completions - 1) of the pass's groups of cars and storing each group's
# piece on a shared volume; then a Job that merges the pieces into one
# recording, the same bytes as one process running the whole pass.
# Kubernetes puts the index in the environment but not the count, so
# WILDTWIN_SHARD_COUNT must equal `completions`. A pod that fails is
# restarted with the same index and keeps the pieces it finished.
#
#   kubectl apply -f cluster/k8s-long-train-job.yaml   # both Jobs; the merge waits
#   kubectl wait --for=condition=complete job/wildtwin-long-train-merge --timeout=24h
#
# The merge pod waits for the shards' Job to complete (it polls the API with
# kubectl, so give its service account `get` on jobs), then merges; it
# names any piece still missing and the shard that runs it. The image is any
# with the wildtwin binary and the repository's sites and consists (e.g.
# built with `cargo install --path .` and a copy of the repository in
# /wildtwin). Every pod is given the same `simulate` flags.
apiVersion: batch/v1
kind: Job
metadata:
  name: wildtwin-long-train
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 3
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: registry.example.com/wildtwin:latest
          workingDir: /wildtwin
          command: ["sh", "-c"]
          args:
            - >-
              wildtwin simulate
              --site sites/cp-12-crib.toml --consist consists/unit-coal-130-loaded.toml
              --pieces /results/long-train/pieces
              --threads 2
              --progress never
          env:
            - name: WILDTWIN_SHARD_COUNT
              value: "16"          # = completions
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
            limits:
              cpu: "2"
              memory: 2Gi
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: wildtwin-results   # ReadWriteMany, shared by the pods
---
apiVersion: batch/v1
kind: Job
metadata:
  name: wildtwin-long-train-merge
spec:
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: registry.example.com/wildtwin:latest
          workingDir: /wildtwin
          command: ["sh", "-c"]
          args:
            - >-
              kubectl wait --for=condition=complete job/wildtwin-long-train --timeout=24h &&
              wildtwin simulate
              --site sites/cp-12-crib.toml --consist consists/unit-coal-130-loaded.toml
              --from-pieces /results/long-train/pieces
              --out /results/long-train/pass.mcap
              --progress never
          resources:
            requests:
              cpu: "1"
              memory: 2Gi
            limits:
              cpu: "1"
              memory: 2Gi
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: wildtwin-results
