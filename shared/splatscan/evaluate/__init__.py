"""Evaluation against gt/: mask association (paper §4.3, Tables 4-5, Fig. 7) and object
detection (Table 6: AP@0.5, COCO AP, LAMR). Entry: ``splatscan.evaluate.run.run_evaluation``."""
