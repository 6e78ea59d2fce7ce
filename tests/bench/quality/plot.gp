# bench-quality's plot: RMSE against rays per pixel, log-log, one panel per scene: the
# uniform curve (mean over seeds) and the best criteria at equal rays.
#   gnuplot -e "dir='build/bench-quality'" -e "n=3" -e "out='tests/bench/figures/error-curves.png'" plot.gp
set terminal pngcairo size 360*n,340 font ",9"
set output out
set multiplot layout 1,n
set logscale xy
set xlabel "rays per pixel"
set ylabel "RMSE"
set key top right font ",7" spacing 0.9
set xtics (8, 16, 32, 64, 128)
set xrange [6:170]
set grid
set datafile separator "\t"
do for [i=0:n-1] {
    set title system(sprintf("cat '%s/plot-%d.title'", dir, i))
    points = sprintf("%s/plot-%d-points.tsv", dir, i)
    m = int(system(sprintf("wc -l < '%s'", points)))
    plot sprintf("%s/plot-%d-uniform.tsv", dir, i) using 1:2 with linespoints lw 2 pt 7 title "uniform", \
         for [k=1:m] points every ::k-1::k-1 using 1:2 with points pt k+3 ps 1.6 \
             title system(sprintf("sed -n %dp '%s' | cut -f3 | tr -d '\"'", k, points))
}
unset multiplot
