from ipd.cli import main

raise SystemExit(main())
