-- flapdyn.insect (placeholder): installs its functions into the flapdyn table.
return function(flapdyn)
end
