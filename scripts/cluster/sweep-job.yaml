# `autopilot sweep` on Kubernetes: an Indexed Job of N shards and a merge Job, on a shared
# volume. `kubectl apply -f scripts/cluster/sweep-job.yaml`, then
# `kubectl wait --for=condition=complete job/autopilot-sweep-merge --timeout=24h` and copy
# /out/$SWEEP/merged off the volume (e.g. `kubectl cp` from a pod that mounts it).
#
# * The image must hold the release binary as `autopilot` on PATH (e.g. a Dockerfile that runs
#   `cargo build --release` and copies target/release/autopilot to /usr/local/bin).
# * The spec comes from the ConfigMap below (replace its spec.toml, or create it from a file:
#   `kubectl create configmap autopilot-sweep-spec --from-file=spec.toml=params/sweeps/example.toml`).
# * Pod K (JOB_COMPLETION_INDEX, 0..N-1) runs `autopilot sweep --shard K/N` into
#   /out/$SWEEP/shard-K. Keep SHARDS equal to `completions`, and SWEEP new for each sweep: the
#   merge Job waits until every shard-K/manifest.json exists (a shard writes its manifest last,
#   atomically, so its presence means the shard is complete), then merges into
#   /out/$SWEEP/merged. Kubernetes has no dependency between Jobs, hence the wait; its
#   activeDeadlineSeconds ends it if a shard never finishes.
# * The volume must be ReadWriteMany (NFS, CephFS, EFS, ...): set storageClassName to one.
apiVersion: v1
kind: ConfigMap
metadata:
  name: autopilot-sweep-spec
data:
  spec.toml: |
    name = "example"
    sampling = "random"
    seed = 1
    samples = 8
    [axes]
    scenario = [1, 2]
    controller = ["ecaa", "new", "asmc", "pid"]
    mode = [{ dt = 1e-4 }]
    duration = 7.0
    yaw = ["sine"]
    initial_rates = { min = [-0.1, -1.0, -0.005], max = [0.1, 1.0, 0.005] }
    inertia_scale = { min = 1.0, max = 2.0 }
    inertia_switch_time = { min = 2.0, max = 5.0 }
    disturbance_scale = { min = 0.5, max = 2.0 }
    disturbance_frequency = { min = 0.5, max = 2.0 }
    k1_scale = [0.75, 1.0, 1.25]
    adaptation_scale = { min = 0.5, max = 2.0 }
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: autopilot-sweep-out
spec:
  accessModes: ["ReadWriteMany"]
  # storageClassName: nfs-client
  resources:
    requests:
      storage: 1Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: autopilot-sweep
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 8
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: autopilot:latest
          command: ["sh", "-c"]
          args:
            - >-
              exec autopilot sweep /spec/spec.toml
              --shard "$JOB_COMPLETION_INDEX/$SHARDS"
              --out "/out/$SWEEP/shard-$JOB_COMPLETION_INDEX"
              --jobs "$JOBS" --quiet
          env:
            - name: SHARDS
              value: "4"
            - name: SWEEP
              value: example-1
            - name: JOBS
              value: "2"
          resources:
            requests:
              cpu: "2"
              memory: 256Mi
          volumeMounts:
            - { name: spec, mountPath: /spec, readOnly: true }
            - { name: out, mountPath: /out }
      volumes:
        - name: spec
          configMap:
            name: autopilot-sweep-spec
        - name: out
          persistentVolumeClaim:
            claimName: autopilot-sweep-out
---
apiVersion: batch/v1
kind: Job
metadata:
  name: autopilot-sweep-merge
spec:
  backoffLimit: 2
  activeDeadlineSeconds: 86400
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: autopilot:latest
          command: ["sh", "-c"]
          args:
            - |
              set -eu
              dirs=""
              k=0
              while [ "$k" -lt "$SHARDS" ]; do dirs="$dirs /out/$SWEEP/shard-$k"; k=$((k + 1)); done
              for d in $dirs; do
                until [ -f "$d/manifest.json" ]; do sleep 30; done
              done
              exec autopilot sweep merge $dirs --out "/out/$SWEEP/merged"
          env:
            - name: SHARDS
              value: "4"
            - name: SWEEP
              value: example-1
          resources:
            requests:
              cpu: 100m
              memory: 128Mi
          volumeMounts:
            - { name: out, mountPath: /out }
      volumes:
        - name: out
          persistentVolumeClaim:
            claimName: autopilot-sweep-out
