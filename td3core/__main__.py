from td3core.cli import main

# reexec: this process is the command's own, so `train` may re-execute it on its product path.
raise SystemExit(main(reexec=True))
