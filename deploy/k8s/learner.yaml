# The learner and the model server: one pod of a one-replica StatefulSet,
# two containers, one PersistentVolumeClaim (from the claim template) mounted
# at /runs in both. UNTESTED: no Kubernetes cluster was available to this
# work; tests/deploy/k8s_test.sh only parses these files and checks the
# fields docs/deploy.md ("Kubernetes") relies on. See that section first.
#
# Inside the pod the learner reaches the model server over the pod's
# loopback (127.0.0.1:50052). Both servers bind 0.0.0.0 so that the
# Services in services.yaml can reach them, and both serve mutual TLS with
# the token only (--refuse-insecure), from the Secret shrinkrl-credentials
# mounted at /etc/shrinkrl/credentials: create it first (docs/deploy.md,
# "Kubernetes"; `shrinkrl credentials --host shrinkrl-learner ...`). Keep
# the Services ClusterIP and apply networkpolicy.yaml as well.
#
# The run settings (task, algorithm, steps, seed, run name, actor count)
# are literals repeated in the three containers here and in actors.yaml:
# change them together. --actors must equal actors.yaml's replicas (the
# learner waits for that many actors before its first batch), and a
# resumed run must be given the flags it started with (config.json; only
# --steps may change).
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: shrinkrl-learner
  labels:
    app.kubernetes.io/name: shrinkrl
    app.kubernetes.io/component: learner
spec:
  # Exactly one learner per run.
  replicas: 1
  # The governing Service is the learner's ClusterIP Service; the recipe
  # uses the Service name, never per-pod DNS names.
  serviceName: shrinkrl-learner
  selector:
    matchLabels:
      app.kubernetes.io/name: shrinkrl
      app.kubernetes.io/component: learner
  template:
    metadata:
      labels:
        app.kubernetes.io/name: shrinkrl
        app.kubernetes.io/component: learner
    spec:
      # The image runs as its `shrinkrl` user; fsGroup makes the claim
      # group-writable for it (the group is added to the processes, whatever
      # the image's own gid is).
      securityContext:
        fsGroup: 999
        fsGroupChangePolicy: OnRootMismatch
      # SIGTERM stops both processes cleanly; the learner stops at its next
      # collection and continues from its last checkpoint (--resume). 60 s is
      # a guess for an update in progress to finish.
      terminationGracePeriodSeconds: 60
      # The certificates and the token: readable by the pod's fsGroup (the
      # image's shrinkrl user), not by others.
      volumes:
        - name: credentials
          secret:
            secretName: shrinkrl-credentials
            defaultMode: 0440
      containers:
        - name: model-server
          # Push deploy/build-image.sh's image to a registry your nodes pull
          # from (or `kind load docker-image` / `minikube image load` it)
          # and name it here and in the other two containers.
          image: localhost/shrinkrl:latest
          imagePullPolicy: IfNotPresent
          command:
            - shrinkrl-model-server
            - --env=hopper
            - --listen=0.0.0.0:50052
            - --state-dir=/runs/k8s-model-server
            - --seed=0
            - --tls-cert=/etc/shrinkrl/credentials/cert.pem
            - --tls-key=/etc/shrinkrl/credentials/key.pem
            - --tls-client-ca=/etc/shrinkrl/credentials/ca.pem
            - --auth-token-file=/etc/shrinkrl/credentials/token
            - --refuse-insecure
          ports:
            - name: model-server
              containerPort: 50052
              protocol: TCP
          readinessProbe:
            exec:
              command: ["shrinkrl", "health", "--timeout=2",
                        "--tls-ca=/etc/shrinkrl/credentials/ca.pem",
                        "--tls-cert=/etc/shrinkrl/credentials/cert.pem",
                        "--tls-key=/etc/shrinkrl/credentials/key.pem", "127.0.0.1:50052"]
            periodSeconds: 5
            timeoutSeconds: 5
            failureThreshold: 3
          # Guesses, not measurements: the replay buffer holds 50 000
          # transitions (model_server/model_server.h), a few MB for Hopper,
          # and one thread trains the dynamics models.
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
            limits:
              memory: 2Gi
          securityContext:
            allowPrivilegeEscalation: false
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: runs
              mountPath: /runs
            - name: credentials
              mountPath: /etc/shrinkrl/credentials
              readOnly: true
        - name: learner
          image: localhost/shrinkrl:latest
          imagePullPolicy: IfNotPresent
          # A StatefulSet pod always restarts its containers, and the learner
          # refuses an existing run directory without --resume, so a small
          # wrapper decides: a checkpoint in /runs/<name>/checkpoints means
          # --resume; a run directory without one (stopped before its first
          # checkpoint) is moved aside; then it execs the learner, which gets
          # SIGTERM itself. $0 is the binary, the arguments are the flags.
          # (No "$(" in the script: Kubernetes would expand $(VAR) there.)
          # A finished run that restarts resumes with no steps left, tells
          # the actors the run is over and exits 0 again (Kubernetes backs
          # off between restarts); delete the workloads when it is done, or
          # raise --steps to extend it.
          command:
            - /bin/sh
            - -c
            - |
              out=runs name=
              for a in "$@"; do
                case "$a" in --out=*) out=${a#--out=} ;; --name=*) name=${a#--name=} ;; esac
              done
              dir=$out/$name
              if ls "$dir"/checkpoints/ckpt-*.ckpt >/dev/null 2>&1; then
                echo "k8s: $dir has a checkpoint: --resume"
                set -- "$@" --resume
              elif [ -e "$dir/config.json" ]; then
                stale=$dir.no-checkpoint-`date +%s`
                echo "k8s: $dir has no checkpoint: moved to $stale"
                mv "$dir" "$stale"
              fi
              exec shrinkrl-learner "$@"
            - shrinkrl-learner
          args:
            - --env=hopper
            - --algo=ppo-mbs
            - --steps=1000000
            - --seed=0
            - --actors=4
            - --out=/runs
            - --name=k8s
            - --listen=0.0.0.0:50051
            - --model-server=127.0.0.1:50052
            - --tls-cert=/etc/shrinkrl/credentials/cert.pem
            - --tls-key=/etc/shrinkrl/credentials/key.pem
            - --tls-client-ca=/etc/shrinkrl/credentials/ca.pem
            - --tls-ca=/etc/shrinkrl/credentials/ca.pem
            - --auth-token-file=/etc/shrinkrl/credentials/token
            - --refuse-insecure
          ports:
            - name: learner
              containerPort: 50051
              protocol: TCP
          readinessProbe:
            exec:
              command: ["shrinkrl", "health", "--timeout=2",
                        "--tls-ca=/etc/shrinkrl/credentials/ca.pem",
                        "--tls-cert=/etc/shrinkrl/credentials/cert.pem",
                        "--tls-key=/etc/shrinkrl/credentials/key.pem", "127.0.0.1:50051"]
            periodSeconds: 5
            timeoutSeconds: 5
            failureThreshold: 3
          # Guesses, not measurements (one process, one update thread).
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
            limits:
              memory: 2Gi
          securityContext:
            allowPrivilegeEscalation: false
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: runs
              mountPath: /runs
            - name: credentials
              mountPath: /etc/shrinkrl/credentials
              readOnly: true
  volumeClaimTemplates:
    - metadata:
        name: runs
      spec:
        accessModes: ["ReadWriteOnce"]
        # The cluster's default StorageClass; set storageClassName to choose.
        # 5Gi is a guess: the run directory keeps CSVs, logs and the newest
        # checkpoints, the model server its snapshots.
        resources:
          requests:
            storage: 5Gi
