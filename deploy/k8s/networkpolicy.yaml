# Ingress to the learner pod: port 50051 from the actor pods only; nothing
# else (the model server's 50052 is reached over the pod's loopback, which
# NetworkPolicy does not filter, and exec readiness probes use no network).
# Enforced only by a network plugin that implements NetworkPolicy (Calico,
# Cilium, ...); elsewhere it is accepted and silently does nothing. UNTESTED
# (no cluster here; see docs/deploy.md "Kubernetes").
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: shrinkrl-learner-ingress
  labels:
    app.kubernetes.io/name: shrinkrl
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: shrinkrl
      app.kubernetes.io/component: learner
  policyTypes: ["Ingress"]
  ingress:
    - from:
        - podSelector:
            matchLabels:
              app.kubernetes.io/name: shrinkrl
              app.kubernetes.io/component: actor
      ports:
        - protocol: TCP
          port: 50051
