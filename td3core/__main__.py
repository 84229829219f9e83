from td3core.cli import main

raise SystemExit(main())
