"""The paper's figures (Zhang et al., S3O, ICML 2024; ../shared/paper/S3O-ICML2024.tex)."""

# Table 2, PCK-T (%), S3O's row; mean over runs where the paper gives a deviation
PCKT_S3O = {"camel": 79.8, "cow": 83.2, "dog": 67.3, "bear": 86.7, "dance-twirl": 84.7,
            "giraffe": 63.1, "tiger": 72.8, "elephant": 71.3, "zebra": 61.5, "deer": 62.1}
PCKT_LASR = {"camel": 75.2, "cow": 80.3, "dog": 60.3, "bear": 83.1, "dance-twirl": 55.3}
PCKT_VISER = {"camel": 71.7, "cow": 73.7, "dog": 65.1, "bear": 72.7, "dance-twirl": 78.3}
PCKT_S3O_DAVIS_MEAN, PCKT_S3O_PLANETZOO_MEAN = 80.4, 66.2
GPU_HOURS = {"DAVIS": 3.8, "PlanetZoo": 4.2, "AMA": 4.9}   # A100 hours per clip, S3O
# AMA table (humans, multi-video training): Chamfer in cm, F@2% and mIoU in %
AMA_S3O = {"Chamfer_cm": 12.9, "F@2%": 55.8, "mIoU": 62.5}
AMA_BANMO = {"Chamfer_cm": 14.6, "F@2%": 53.9, "mIoU": 61.8}
# no motion at all (the keypoints stay put), ../shared/data/README.md and the brief
NO_MOTION = {"dog": 12.9, "horsejump-high": 11.3, "breakdance": 7.9, "camel": 53.2, "cow": 55.8,
             "dance-twirl": 24.2}


def paper_table():
    from .table import markdown
    rows = [["PCK-T (DAVIS)", "camel 79.8, cow 83.2, dog 67.3, bear 86.7, dance-twirl 84.7 (mean 80.4)",
             "LASR dog 60.3, ViSER dog 65.1", "Table 2"],
            ["PCK-T (PlanetZoo, 180° camera)", "giraffe 63.1, tiger 72.8, elephant 71.3, zebra 61.5 (mean 66.2)",
             "LASR 62.8, ViSER 60.3 (means)", "Table 2"],
            ["Chamfer / F@2% / mIoU (AMA humans)", "12.9 cm / 55.8 % / 62.5 %", "BANMo 14.6 cm / 53.9 % / 61.8 %",
             "AMA table"],
            ["time per clip", "3.8 (DAVIS), 4.2 (PlanetZoo), 4.9 (AMA) A100 GPU-hours", "LASR 9.1, ViSER 10.4", "Tables 2, AMA"]]
    return markdown(["measure", "S3O (paper)", "others (paper)", "where"], rows)
