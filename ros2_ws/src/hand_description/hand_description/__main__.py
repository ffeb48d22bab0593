"""python -m hand_description ..."""

from .cli import main

raise SystemExit(main())
