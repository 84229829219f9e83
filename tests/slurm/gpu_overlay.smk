# Used by test_slurm.sh: with the slurm + slurm-gpu profiles on a cluster advertising (fake)
# GPUs, the `train` job must be allocated gres/gpu and see CUDA_VISIBLE_DEVICES. As in the
# workflow, every rule but training is local (it runs on the submitting host, not as a job).


localrules:
    all,
    summary,


rule all:
    input:
        "out/summary.txt",


rule train:
    output:
        "out/train.txt",
    threads: 1
    shell:
        "echo train CUDA_VISIBLE_DEVICES=${{CUDA_VISIBLE_DEVICES:-none}} > {output}"


rule summary:
    input:
        "out/train.txt",
    output:
        "out/summary.txt",
    shell:
        "cat {input} > {output}; echo summary CUDA_VISIBLE_DEVICES=${{CUDA_VISIBLE_DEVICES:-none}} >> {output}"
