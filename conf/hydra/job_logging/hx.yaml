# hx's job logging: hx's own lines (logger "hx") on the console as they are, info to stdout and
# warnings/errors to stderr, and everything with a time stamp in the job's log file
# <output dir>/<job name>.log. Other libraries speak only from WARNING up.
version: 1
formatters:
  console:
    format: '%(message)s'
  file:
    format: '[%(asctime)s][%(name)s][%(levelname)s] %(message)s'
filters:
  below_warning:
    (): hx.core.console.BelowWarning
handlers:
  stdout:
    class: logging.StreamHandler
    formatter: console
    stream: ext://sys.stdout
    filters: [below_warning]
  stderr:
    class: logging.StreamHandler
    formatter: console
    stream: ext://sys.stderr
    level: WARNING
  file:
    class: logging.FileHandler
    formatter: file
    filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
loggers:
  hx:
    level: INFO
    handlers: [stdout, stderr, file]
    propagate: false
root:
  level: WARNING
  handlers: [stdout, stderr, file]
disable_existing_loggers: false
