site_name: cerlp-vln
site_description: Camera images to a metric virtual scan, a learned local planner for any rectangular robot, and CLIP vision-language navigation (CeRLP).
docs_dir: docs
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy]
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
hooks:
  - docs/hooks.py
exclude_docs: |
  hooks.py
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
nav:
  - Getting started: index.md
  - The pipeline:
      - Depth and calibration: calibration.md
      - The virtual scan: scan.md
      - Local planners: planners.md
      - Safety layer: safety.md
      - High level and exploration: high-level.md
      - Instructions and errands: instructions.md
      - Learned perception: perception.md
  - Training the planner: training.md
  - Robots and cameras: robots.md
  - Worlds:
      - Scenes: scenes.md
      - Pedestrians: pedestrians.md
  - Evaluation: evaluation.md
  - ROS 2: ros2.md
  - CLI reference: cli.md
  - Architecture: architecture.md
  - Security: security.md
  - Results: results.md
