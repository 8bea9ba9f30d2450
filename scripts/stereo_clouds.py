from octotune.workflow import job_log, stereo_clouds_job

with job_log(snakemake.log[0]):
    stereo_clouds_job(snakemake.input.dataset, snakemake.input.keyframes, snakemake.params.matcher,
                      snakemake.params.speckles, snakemake.params.point_cloud, snakemake.params.mapping,
                      snakemake.output.traces, snakemake.output.naive, snakemake.wildcards.dataset)
