apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: splatscan
resources:
  - namespace.yaml
  - config.yaml
  - infrastructure.yaml
  - api.yaml
  - worker-ingestion.yaml
  - worker-reconstruction.yaml
  - worker-detection.yaml
  - worker-codebook.yaml
  - worker-evaluation.yaml
  - watchdog.yaml
