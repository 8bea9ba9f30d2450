# For `snakemake --sdm conda`: the same pins as requirements.txt (keep them in step).
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - octomap=1.9.8   # graph2tree and convert_octree (Debian's octomap-tools 1.9.7 is the reference here)
  - pip
  - pip:
      - opencv-python-headless==5.1.0.95
      - open3d-cpu==0.20.0
      - numpy==2.4.6
      - pandas==3.1.2
      - pyarrow==26.0.1
      - scikit-learn==1.9.1
      - scikit-image==0.26.0
      - numba==0.68.1
      - matplotlib==3.11.2
      - jsonschema==4.26.0
      - PyYAML==6.0.4
      - -e ..          # the octotune package of this workflow
