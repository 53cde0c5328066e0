import sys

from cyborgsim.runs import interrupts

interrupts.install()  # before the heavy imports: a Ctrl-C during them is not lost
try:
    from cyborgsim.cli import main
except KeyboardInterrupt:  # stopped while starting: nothing was recorded
    print("interrupted", file=sys.stderr)
    sys.exit(interrupts.exit_code())

sys.exit(main())
