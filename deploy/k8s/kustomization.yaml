# kubectl apply -k deploy/k8s [-n NAMESPACE]
# The image: `kustomize edit set image vantage=REGISTRY/vantage:TAG` (or edit
# newName/newTag below) to run an image pushed to a registry.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - recognition.yaml
  - session.yaml
labels:
  - pairs:
      app.kubernetes.io/part-of: vantage
    includeSelectors: false
images:
  - name: vantage
    newTag: latest
