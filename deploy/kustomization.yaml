# kubectl apply -k deploy/   (needs KEDA installed, and the splatscan-secrets Secret: docs/kubernetes.md)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: splatscan
resources:
  - namespace.yaml
  - config.yaml
  - infrastructure.yaml
  - migrate.yaml
  - api.yaml
  - ingress.yaml
  - worker-ingestion.yaml
  - worker-reconstruction.yaml
  - worker-detection.yaml
  - worker-codebook.yaml
  - worker-register.yaml
  - worker-checks.yaml
  - worker-evaluation.yaml
  - worker-compare.yaml
  - worker-design-check.yaml
  - watchdog.yaml
