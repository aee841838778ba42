from sphere_tools.cli import main

raise SystemExit(main())
