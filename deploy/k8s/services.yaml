# Services for the learner (50051, for the actors) and the model server
# (50052), both on the learner StatefulSet's one pod. UNTESTED (no cluster
# here; see docs/deploy.md "Kubernetes"). Both servers take only mutual TLS
# with the token (learner.yaml); still keep these ClusterIP and apply
# networkpolicy.yaml, so that nothing outside the run can even try.
apiVersion: v1
kind: Service
metadata:
  name: shrinkrl-learner
  labels:
    app.kubernetes.io/name: shrinkrl
    app.kubernetes.io/component: learner
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: shrinkrl
    app.kubernetes.io/component: learner
  ports:
    - name: learner
      port: 50051
      targetPort: 50051
      protocol: TCP
---
# The learner in the same pod uses 127.0.0.1:50052, not this Service; it
# names the port for a learner moved to a pod of its own (networkpolicy.yaml
# then needs a rule for it: as shipped no other pod reaches 50052).
apiVersion: v1
kind: Service
metadata:
  name: shrinkrl-model-server
  labels:
    app.kubernetes.io/name: shrinkrl
    app.kubernetes.io/component: learner
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: shrinkrl
    app.kubernetes.io/component: learner
  ports:
    - name: model-server
      port: 50052
      targetPort: 50052
      protocol: TCP
