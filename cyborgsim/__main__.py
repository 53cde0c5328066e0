import sys

from cyborgsim.runs import interrupts

interrupts.install()  # before the heavy imports: a Ctrl-C during them is not lost
try:
    from cyborgsim.cli import main
except KeyboardInterrupt:  # stopped while starting: nothing was recorded
    print("interrupted", file=sys.stderr)
    interrupts.exit_with(interrupts.exit_code())

interrupts.exit_with(main())
