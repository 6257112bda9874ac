"""``python -m burnbake``: the same command line as the ``burnbake`` script."""

from burnbake.cli.main import main

if __name__ == "__main__":
    main()
