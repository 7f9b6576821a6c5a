# The actors: a Deployment of N replicas, each one `shrinkrl-actor`
# connecting to the learner's Service (shrinkrl-learner:50051, the
# Service's name in this namespace). UNTESTED (no cluster here; see
# docs/deploy.md "Kubernetes"). Actors listen on nothing, so they have no
# ports, Service or probe; ids are assigned by the learner (no --actor-id),
# and each id gets its own environment streams from the shared --seed.
# They connect with mutual TLS and the token, from the Secret
# shrinkrl-credentials (learner.yaml); the learner's certificate must hold
# the Service name shrinkrl-learner (`shrinkrl credentials --host`).
#
# replicas must equal the learner's --actors (learner.yaml) at the start:
# the learner waits for that many before its first batch. Later, scale
# freely (`kubectl scale deployment/shrinkrl-actor --replicas=8`): every
# batch is split between the actors connected. An actor exits 0 when the
# run is over and Kubernetes starts it again; it then retries the learner
# forever, so scale to 0 or delete the Deployment when the run is done.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: shrinkrl-actor
  labels:
    app.kubernetes.io/name: shrinkrl
    app.kubernetes.io/component: actor
spec:
  replicas: 4
  selector:
    matchLabels:
      app.kubernetes.io/name: shrinkrl
      app.kubernetes.io/component: actor
  template:
    metadata:
      labels:
        app.kubernetes.io/name: shrinkrl
        app.kubernetes.io/component: actor
    spec:
      terminationGracePeriodSeconds: 10
      # The Secret's files are group-readable (0440) for the image's user.
      securityContext:
        fsGroup: 999
      volumes:
        - name: credentials
          secret:
            secretName: shrinkrl-credentials
            defaultMode: 0440
      containers:
        - name: actor
          image: localhost/shrinkrl:latest
          imagePullPolicy: IfNotPresent
          command:
            - shrinkrl-actor
            - --env=hopper
            - --learner=shrinkrl-learner:50051
            - --seed=0
            - --tls-cert=/etc/shrinkrl/credentials/cert.pem
            - --tls-key=/etc/shrinkrl/credentials/key.pem
            - --tls-ca=/etc/shrinkrl/credentials/ca.pem
            - --auth-token-file=/etc/shrinkrl/credentials/token
          # Guesses, not measurements: one thread steps the environments
          # and runs the policy.
          resources:
            requests:
              cpu: "1"
              memory: 256Mi
            limits:
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: credentials
              mountPath: /etc/shrinkrl/credentials
              readOnly: true
