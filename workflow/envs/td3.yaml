# Software of every rule (used with --software-deployment-method conda). The exact pins of the
# whole environment are in environment.lock, the source of versions; these are the direct needs
# of td3core and the workflow scripts, at the lock's versions (tests/test_pins.py checks them). Rendering (Figure 1) also needs an offscreen OpenGL from the OS:
# Debian's libegl1 + libegl-mesa0 (MUJOCO_GL=egl, the default) or libosmesa6 (MUJOCO_GL=osmesa).
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - --extra-index-url https://download.pytorch.org/whl/cpu
      - torch==2.13.0
      - gymnasium==1.4.0
      - mujoco==4.0.1
      - numpy==2.4.6
      - pandas==3.1.2
      - scipy==1.17.1
      - matplotlib==3.11.2
      - pillow==13.0.0
      - PyYAML==6.0.4
      - tensorboard==2.22.0
# Jobs import td3core and td3workflow (in workflow/td3workflow) by name: in such an environment, install the
# checkout into it too (pip install --no-deps -e .), as workflow/setup.sh does into .venv. The
# project's tested route is .venv; conda deployment is not run by CI.
