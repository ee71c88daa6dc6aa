# The run's messages: plain on the console (stderr, beside the progress bars), with time, level and
# logger in the job's log file (<hydra.job.name>.log in the run directory).
version: 1
formatters:
  console:
    format: "%(message)s"
  file:
    format: "[%(asctime)s][%(name)s][%(levelname)s] - %(message)s"
handlers:
  console:
    class: logging.StreamHandler
    formatter: console
    stream: ext://sys.stderr
  file:
    class: logging.FileHandler
    formatter: file
    filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
root:
  level: INFO
  handlers: [console, file]
disable_existing_loggers: false
